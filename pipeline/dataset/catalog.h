// Finding motion files under the inputs, naming their subject and trial, and assigning the split.
#pragma once

#include <string>
#include <vector>

namespace ego4o::dataset {

enum class SourceFormat { kAmc, kBvh, kExpmapCsv };

struct SourceFile {
  std::string path;
  SourceFormat format;
  std::string asf_path;  // AMC only: the skeleton file it goes with
  std::string corpus;    // cmu, hdm05, bandai, expmap, smpl-template
  std::string subject;   // e.g. cmu-07, hdm05-mm, expmap-test, bandai
  std::string trial;     // a key that is equal for the same recording in two formats (e.g. cmu:07_03)
  std::string split;     // filled by assign_splits
};

// Walks files and folders (recursively), detects the format by extension and content, pairs AMC
// files with their ASF, and drops a recording that appears twice (the same CMU trial as AMC and
// as BVH; the AMC is kept, being CMU's own format). Unreadable paths throw with the path.
std::vector<SourceFile> discover_sources(const std::vector<std::string>& inputs, std::vector<std::string>* notes);

struct SplitOptions {
  std::string by = "subject";  // subject | file
  // Held-out subjects for split-by subject (data README's default evaluation set).
  std::vector<std::string> val_subjects = {"hdm05-mm", "hdm05-tr",    "cmu-07", "cmu-55",
                                           "cmu-131",  "expmap-test", "bandai"};
  double val_fraction = 0.2;  // split-by file: the share of files held out (seeded)
  uint64_t seed = 0;
  // Corpora never used for training (licence: Bandai Namco is CC BY-NC; evaluation only).
  std::vector<std::string> eval_only_corpora = {"bandai"};
};

void assign_splits(std::vector<SourceFile>& files, const SplitOptions& opt);

std::string format_name(SourceFormat f);

}  // namespace ego4o::dataset
