// A built ego4o dataset on disk (manifest.json + raw little-endian float32 tensors) and its loader.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace ego4o::dataset {

constexpr int kDatasetVersion = 1;  // manifest.json "version": bumped only for an incompatible layout
constexpr int kFeatureDim = 263;
constexpr int kJoints = 22;
constexpr int kImuLocations = 5;
constexpr int kImuValues = 12;  // acc_world_mps2 (3, free acceleration) + R_world_sensor (9, row-major)

// One split (train or val) of windows, all of the same length. Layout on disk (docs/DATA.md):
//   <split>/features.f32  windows x frames x 263   raw (un-normalised) HumanML3D features
//   <split>/joints.f32    windows x frames x 22 x 3 aligned global joint positions, metres
//   <split>/imu.f32       windows x frames x 5 x 12 per location: acc (3) then R row-major (9);
//                         an absent sample is all zeros (conventions.md "Missing sensors")
//   <split>/imu_noisy.f32 same layout, through the noise model (only when built with noise on)
//   <split>/windows.json  per window: clip index, start frame, description id, mirrored flag, playback speed
// Frame t of features, joints and imu is the same instant (features row t uses frames t, t+1).
struct Split {
  int64_t windows = 0;
  int frames = 0;
  std::vector<float> features;
  std::vector<float> joints;
  std::vector<float> imu;           // clean synthetic IMUs
  std::vector<float> imu_noisy;     // the noise-augmented copy (<split>/imu_noisy.f32); empty if built with --noise off
  std::vector<int> description_id;  // per window, index into Dataset::descriptions
  std::vector<int> clip_id;         // per window, index into Dataset::clips
  std::vector<std::string> subject;  // per window
  std::vector<int> start;            // per window, first frame in the clip at the dataset fps
  std::vector<bool> mirrored;        // per window
  std::vector<double> speed;         // per window: playback speed of a training copy (1 = as recorded)

  const float* window_features(int64_t w) const { return features.data() + w * frames * kFeatureDim; }
  const float* window_joints(int64_t w) const { return joints.data() + w * frames * kJoints * 3; }
  const float* window_imu(int64_t w, bool noisy) const {
    return (noisy ? imu_noisy : imu).data() + w * frames * kImuLocations * kImuValues;
  }
};

struct ClipInfo {
  std::string source;   // path of the source file
  std::string subject;  // e.g. "cmu-07", "hdm05-mm"
  std::string split;    // "train" or "val"
  double source_fps = 0;
  int frames = 0;  // at the dataset fps
  int description_id = -1;
};

struct Dataset {
  std::string dir;
  double fps = 30.0;
  int window = 150;
  std::array<float, kFeatureDim> mean{};  // training-split statistics, per-group pooled std
  std::array<float, kFeatureDim> std{};
  std::vector<std::string> descriptions;
  std::vector<std::string> texts;  // per description: a KIT-ML sentence or empty
  std::vector<ClipInfo> clips;
  Split train;
  Split val;
  std::string manifest_sha256;  // provenance for models trained on it
};

// Loads manifest and tensors; throws std::runtime_error naming the file on any inconsistency.
// `load_tensors = false` reads only the manifest.
Dataset load_dataset(const std::string& dir, bool load_tensors = true);

}  // namespace ego4o::dataset
