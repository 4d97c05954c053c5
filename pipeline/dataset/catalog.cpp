// Source discovery, de-duplication and subject-wise splitting.
#include "pipeline/dataset/catalog.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <regex>
#include <set>
#include <stdexcept>

#include "pipeline/mocap/mocap.h"

namespace ego4o::dataset {

namespace fs = std::filesystem;

std::string format_name(SourceFormat f) {
  switch (f) {
    case SourceFormat::kAmc:
      return "amc";
    case SourceFormat::kBvh:
      return "bvh";
    case SourceFormat::kExpmapCsv:
      return "expmap-csv";
  }
  return "?";
}

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool contains(const std::string& hay, const std::string& needle) { return hay.find(needle) != std::string::npos; }

// Subject and trial from the path, per corpus naming (data README).
void name_source(SourceFile& f) {
  const fs::path p(f.path);
  const std::string stem = p.stem().string();
  const std::string lp = lower(p.generic_string());
  static const std::regex cmu_trial(R"((\d{2,3})_(\d{2}))");
  static const std::regex hdm_actor(R"(HDM_([a-z]{2})_)");
  std::smatch m;
  if (f.format == SourceFormat::kExpmapCsv) {
    f.corpus = "expmap";
    const std::string split_dir = p.parent_path().parent_path().filename().string();  // train|test
    f.subject = "expmap-" + split_dir;
    f.trial = "expmap:" + split_dir + "/" + p.parent_path().filename().string() + "/" + stem;
  } else if (std::regex_search(stem, m, hdm_actor)) {
    f.corpus = "hdm05";
    f.subject = "hdm05-" + m[1].str();
    f.trial = "hdm05:" + stem;
  } else if (contains(lp, "bandai")) {
    f.corpus = "bandai";
    f.subject = "bandai";
    f.trial = "bandai:" + stem;
  } else if (contains(lp, "smpl22-template")) {
    f.corpus = "smpl-template";
    f.subject = "smpl-template";
    f.trial = "smpl-template:" + stem;
  } else if (std::regex_search(stem, m, cmu_trial)) {
    f.corpus = "cmu";
    // Subjects print with at least two digits (cmu-07, cmu-131) as CMU names them.
    char subj[16];
    std::snprintf(subj, sizeof subj, "%02d", std::stoi(m[1].str()));
    f.subject = std::string("cmu-") + subj;
    f.trial = std::string("cmu:") + subj + "_" + m[2].str();
  } else {
    f.corpus = "other";
    f.subject = "other-" + p.parent_path().filename().string();
    f.trial = "other:" + p.generic_string();
  }
}

// The first non-blank line (load_motion skips blank ones too) holds 117 comma-separated values.
bool looks_like_expmap_row(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    return std::count(line.begin(), line.end(), ',') == 116;
  }
  return false;
}

void add_file(const fs::path& p, std::vector<SourceFile>& out) {
  const std::string ext = lower(p.extension().string());
  SourceFile f;
  f.path = p.string();
  if (ext == ".amc") {
    f.format = SourceFormat::kAmc;
    // The skeleton lookup load_motion uses (07_03 -> 07.asf beside it, HDM_bd_... -> asf/HDM_bd.asf). None
    // found: the clip fails when it is loaded, counted and noted like any unreadable file, not the build.
    f.asf_path = mocap::find_asf_for(f.path).value_or("");
  } else if (ext == ".bvh") {
    f.format = SourceFormat::kBvh;
  } else if ((ext == ".txt" || ext == ".csv") && looks_like_expmap_row(p)) {
    f.format = SourceFormat::kExpmapCsv;
  } else {
    return;
  }
  name_source(f);
  out.push_back(std::move(f));
}

// Collects the regular files under `dir`, following symlinked folders, each real folder once: a link back up
// (x/up -> ..) would otherwise loop until the path is too long, and one unreadable folder must not end the
// walk. What cannot be read is noted and left out.
void walk(const fs::path& dir, std::set<fs::path>& walked, std::vector<fs::path>& files,
          std::vector<std::string>* notes) {
  std::error_code ec;
  const fs::path real = fs::canonical(dir, ec);
  if (ec) {
    if (notes) notes->push_back(dir.string() + ": skipped (" + ec.message() + ")");
    return;
  }
  if (!walked.insert(real).second) return;  // reached again through a symlink
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code type_ec;
    if (it->is_directory(type_ec)) {
      walk(it->path(), walked, files, notes);
    } else if (it->is_regular_file(type_ec)) {
      files.push_back(it->path());
    } else if (type_ec && notes) {
      notes->push_back(it->path().string() + ": skipped (" + type_ec.message() + ")");
    }
  }
  if (ec && notes) notes->push_back(dir.string() + ": not read to the end (" + ec.message() + ")");
}

}  // namespace

std::vector<SourceFile> discover_sources(const std::vector<std::string>& inputs, std::vector<std::string>* notes) {
  std::vector<SourceFile> all;
  for (const auto& in : inputs) {
    const fs::path p(in);
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) {
      add_file(p, all);
    } else if (fs::is_directory(p, ec)) {
      std::vector<fs::path> files;
      std::set<fs::path> walked;
      walk(p, walked, files, notes);
      std::sort(files.begin(), files.end());
      for (const auto& f : files) add_file(f, all);
    } else {
      throw std::runtime_error(in + ": no such file or folder");
    }
  }
  // The SMPL template BVH is a rest-pose reference, not a performance.
  std::vector<SourceFile> out;
  std::map<std::string, size_t> by_trial;
  for (auto& f : all) {
    if (f.corpus == "smpl-template") {
      if (notes) notes->push_back(f.path + ": skipped (a skeleton template, not a motion)");
      continue;
    }
    auto it = by_trial.find(f.trial);
    if (it == by_trial.end()) {
      by_trial[f.trial] = out.size();
      out.push_back(f);
      continue;
    }
    SourceFile& kept = out[it->second];
    // AMC is preferred over the BVH conversion of the same trial, unless its skeleton is missing.
    const auto usable = [](const SourceFile& s) { return s.format != SourceFormat::kAmc || !s.asf_path.empty(); };
    const bool prefer_new =
        usable(f) && (!usable(kept) || (f.format == SourceFormat::kAmc && kept.format != SourceFormat::kAmc));
    if (notes) {
      notes->push_back((prefer_new ? kept.path : f.path) + ": skipped, the same recording as " +
                       (prefer_new ? f.path : kept.path));
    }
    if (prefer_new) kept = f;
  }
  return out;
}

void assign_splits(std::vector<SourceFile>& files, const SplitOptions& opt) {
  if (opt.by != "subject" && opt.by != "file") throw std::invalid_argument("--split-by must be subject or file");
  const std::set<std::string> val(opt.val_subjects.begin(), opt.val_subjects.end());
  const std::set<std::string> eval_only(opt.eval_only_corpora.begin(), opt.eval_only_corpora.end());
  std::mt19937_64 rng(opt.seed ^ 0x5eed5eedULL);
  if (opt.by == "subject") {
    bool any_val = false;
    for (auto& f : files) {
      f.split = (val.count(f.subject) || eval_only.count(f.corpus)) ? "val" : "train";
      any_val |= f.split == "val" && !eval_only.count(f.corpus);
    }
    if (!any_val) {
      // None of the default held-out subjects is among the inputs: hold out whole subjects at random
      // until the requested share of files is reached.
      std::vector<std::string> subjects;
      for (const auto& f : files) {
        if (!eval_only.count(f.corpus)) subjects.push_back(f.subject);
      }
      std::sort(subjects.begin(), subjects.end());
      subjects.erase(std::unique(subjects.begin(), subjects.end()), subjects.end());
      std::shuffle(subjects.begin(), subjects.end(), rng);
      size_t held = 0;
      const size_t target = static_cast<size_t>(opt.val_fraction * static_cast<double>(files.size()) + 0.5);
      std::set<std::string> chosen;
      for (const auto& s : subjects) {
        if (held >= target || chosen.size() + 1 >= subjects.size()) break;
        chosen.insert(s);
        held += std::count_if(files.begin(), files.end(), [&](const SourceFile& f) { return f.subject == s; });
      }
      for (auto& f : files) {
        if (chosen.count(f.subject)) f.split = "val";
      }
    }
  } else {
    std::vector<size_t> idx;
    for (size_t i = 0; i < files.size(); ++i) {
      files[i].split = eval_only.count(files[i].corpus) ? "val" : "train";
      if (!eval_only.count(files[i].corpus)) idx.push_back(i);
    }
    std::shuffle(idx.begin(), idx.end(), rng);
    const size_t n_val = static_cast<size_t>(opt.val_fraction * static_cast<double>(idx.size()) + 0.5);
    for (size_t k = 0; k < n_val && k < idx.size(); ++k) files[idx[k]].split = "val";
  }
}

}  // namespace ego4o::dataset
