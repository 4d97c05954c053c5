// `ego4o dataset build`: real mocap -> SMPL-22 -> windows of HumanML3D features, joints and synthetic IMUs.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "pipeline/core/motion.h"
#include "pipeline/dataset/catalog.h"
#include "pipeline/imu/noise.h"

namespace ego4o::dataset {

struct BuildOptions {
  std::vector<std::string> inputs;
  std::string out_dir;
  double fps = 30.0;
  int window = 150;              // frames; features drop one and are cut to a multiple of 4 (150 -> 148)
  int stride = 30;               // training windows start every `stride` frames
  int val_stride = 0;            // evaluation windows; 0 = non-overlapping (= window)
  double device_rate_hz = 60.0;  // the simulated sensors' sample rate, where the noise model applies
  // The noisy copy's dropouts are bridged up to this gap on the way to the model rate, as the live resampler
  // bridges them up to the daemon's stream.stale_after_s (0.5 s by default); a longer gap leaves zeros. At
  // 0.1 s (the clean resampler's limit), 0.8 % of the noisy sensor-frames were zeros inside active slots,
  // which a live stream with the same noise never shows.
  double noisy_max_gap_s = 0.5;
  bool noise = true;   // also write noise-augmented IMUs (imu_noisy.f32); clean IMUs are always written
  bool mirror = true;  // add mirrored copies of training clips (never of evaluation clips)
  // Playback-speed copies of training clips (never of evaluation clips): the motion is replayed s times faster
  // (s < 1: slower) and its IMUs are synthesised from the replayed motion, so accelerations scale with s^2.
  // {1.0} = no augmentation. Each copy is also mirrored when `mirror` is on.
  std::vector<double> speeds = {1.0};
  SplitOptions split;
  uint64_t seed = 0;
  int threads = 2;
  imu::NoiseConfig noise_config;  // the defaults of pipeline/imu/noise.h
};

// What the builder needs from a source file: its SMPL-22 motion at the source rate (retargeted, Y up,
// floor at 0), its description and optional sentence.
struct LoadedClip {
  core::SmplMotion motion;
  std::string description;
  std::string text;
};
using ClipLoader = std::function<LoadedClip(const SourceFile&)>;

// The loader of the shipped importers (pipeline/mocap).
LoadedClip load_clip(const SourceFile& file);

struct BuildSummary {
  int clips = 0;
  int clips_failed = 0;
  long train_windows = 0;
  long val_windows = 0;
  long windows_dropped = 0;  // windows left out for a non-finite value (each named in notes)
  double seconds = 0;
  std::vector<std::string> notes;
};

using ProgressFn = std::function<void(const std::string& line)>;

// Builds DIR/manifest.json and DIR/{train,val}/... (docs/DATA.md). A file that fails to import is
// reported, counted and skipped; the rest of the build goes on.
BuildSummary build_dataset(const BuildOptions& options, const ClipLoader& loader = load_clip,
                           const ProgressFn& progress = {});

// Mirrors a motion left <-> right (negate x, swap partner joints, R -> M R M with M = diag(-1, 1, 1)).
core::SmplMotion mirror_motion(const core::SmplMotion& m);

}  // namespace ego4o::dataset
