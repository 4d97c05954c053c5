// `ego4o dataset build|inspect`: build a training/evaluation dataset from real mocap, and report on one.
#include <spdlog/spdlog.h>

#include <iostream>
#include <memory>

#include "daemon/commands.h"
#include "pipeline/dataset/builder.h"
#include "pipeline/dataset/dataset.h"
#include "pipeline/dataset/inspect.h"

namespace ego4o::daemon {

namespace {

struct BuildArgs {
  dataset::BuildOptions o;
  std::string noise = "on";
  std::string mirror = "on";
  std::string split_by = "subject";
  std::vector<std::string> val_subjects;
  double val_fraction = 0.2;
};

int run_build(BuildArgs& a) {
  auto& o = a.o;
  o.noise = a.noise == "on";
  o.mirror = a.mirror == "on";
  o.split.by = a.split_by;
  o.split.val_fraction = a.val_fraction;
  if (!a.val_subjects.empty()) o.split.val_subjects = a.val_subjects;
  const auto sum =
      dataset::build_dataset(o, dataset::load_clip, [](const std::string& line) { std::cout << line << std::endl; });
  std::cout << "built " << o.out_dir << ": " << sum.clips << " clips (" << sum.clips_failed << " failed), "
            << sum.train_windows << " train + " << sum.val_windows << " val windows in " << sum.seconds << " s";
  if (sum.windows_dropped > 0) std::cout << "; " << sum.windows_dropped << " window(s) dropped for non-finite values";
  std::cout << "\n";
  return sum.clips_failed > 0 && sum.clips == 0 ? 1 : 0;
}

int run_inspect(const std::string& dir, bool as_json) {
  const auto d = dataset::load_dataset(dir);
  const auto report = dataset::inspect_dataset(d);
  if (as_json) {
    std::cout << report.dump(2) << "\n";
  } else {
    std::cout << dataset::format_inspection(report);
  }
  return report["problems"].empty() ? 0 : 2;
}

}  // namespace

void add_dataset_command(CLI::App& app, int& rc) {
  auto* ds = app.add_subcommand("dataset", "Build or inspect a dataset of motion windows with synthetic IMUs");
  ds->require_subcommand(1);

  auto args = std::make_shared<BuildArgs>();
  auto* build = ds->add_subcommand("build", "Import mocap files and write windows, features, joints and IMUs");
  build->add_option("--input", args->o.inputs, "Motion files or folders (ASF/AMC, BVH, CMU exp-map CSV)")
      ->required()
      ->check(CLI::ExistingPath);
  build->add_option("--out", args->o.out_dir, "Output dataset folder")->required();
  build->add_option("--fps", args->o.fps, "Frame rate of the dataset")->check(CLI::Range(1.0, 240.0));
  build->add_option("--window", args->o.window, "Window length in frames (features keep a multiple of 4)")
      ->check(CLI::Range(9, 10000));
  build->add_option("--stride", args->o.stride, "Frames between training windows")->check(CLI::Range(1, 10000));
  build->add_option("--val-stride", args->o.val_stride, "Frames between evaluation windows (0 = window)");
  build->add_option("--noise", args->noise, "Also write noise-augmented IMUs")->check(CLI::IsMember({"on", "off"}));
  build->add_option("--mirror", args->mirror, "Add mirrored training clips")->check(CLI::IsMember({"on", "off"}));
  build->add_option("--speeds", args->o.speeds, "Playback speeds of training copies, e.g. 0.8,1,1.25 (1 = as recorded)")
      ->delimiter(',')
      ->check(CLI::Range(0.25, 4.0));
  build->add_option("--split-by", args->split_by, "Hold out whole subjects or files")
      ->check(CLI::IsMember({"subject", "file"}));
  build->add_option("--val-subjects", args->val_subjects, "Held-out subjects (default: the data README's set)");
  build->add_option("--val-fraction", args->val_fraction, "Share held out when splitting by file")
      ->check(CLI::Range(0.0, 0.9));
  build->add_option("--seed", args->o.seed, "Seed of the noise model and the file split");
  build->add_option("--threads", args->o.threads, "Worker threads")->check(CLI::Range(1, 64));
  build->callback([args, &rc] { rc = run_build(*args); });

  auto dir = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  auto* inspect = ds->add_subcommand("inspect", "Counts, durations, statistics and a sanity report");
  inspect->add_option("dir", *dir, "Dataset folder")->required()->check(CLI::ExistingDirectory);
  inspect->add_flag("--json", *as_json, "Print the report as JSON");
  inspect->callback([dir, as_json, &rc] { rc = run_inspect(*dir, *as_json); });
}

}  // namespace ego4o::daemon
