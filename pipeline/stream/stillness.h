// Detecting that the wearer holds still (every present sensor quiet for a few seconds), for calibration.
#pragma once

#include <array>
#include <deque>

#include "pipeline/core/imu_location.h"
#include "pipeline/stream/resampler.h"

namespace ego4o::stream {

// Thresholds of "still" (imu-synthesis.md §5: TransPose and MobilePoser average 3 s of a held pose).
// A resting consumer IMU shows an accelerometer noise of ~0.01-0.05 m/s² and a gyro noise of
// ~0.01 rad/s; a person trying to stand still sways by ~1 degree. The defaults sit above those.
struct StillnessConfig {
  double window_s = 3.0;
  double acc_std_max_mps2 = 0.25;            // per-axis standard deviation over the window
  double gyro_max_radps = 0.2;               // peak |gyro| over the window (sensors that report one)
  double orientation_spread_max_rad = 0.05;  // ~3 deg: max angle of any sample from the window mean
  core::ImuMask required_mask = 0;           // sensors that must be present (0: whichever are present)

  void validate() const;  // throws std::invalid_argument naming the field
};

// Mean of one sensor over a still window, in device terms (what calibration solves from).
struct StillMean {
  bool valid = false;                      // present in every frame of the window and has an orientation
  Quat q_world_sensor = Quat::Identity();  // sign-aligned arithmetic mean, normalised (TransPose)
  Vec3 acc_mps2 = Vec3::Zero();
  bool acc_includes_gravity = true;
  uint32_t sensor_id = 0;
};

// Fed with every resampled frame; keeps the trailing run of still frames (up to the window). The
// sensors judged are those present, with an orientation, in the newest frame (at least one, and
// every sensor of required_mask); the run holds only frames where all of them are present, so a
// sensor that connects restarts the run and will be calibrated too. When any judged sensor moves,
// the run shrinks from its old end until it is still again.
class StillnessDetector {
 public:
  explicit StillnessDetector(StillnessConfig cfg = {}, int frame_rate_hz = 30);

  // Returns still() after adding `f`.
  bool feed(const ResampledFrame& f);
  void reset();

  bool still() const { return static_cast<int>(run_.size()) >= window_frames_ && mask_ != 0; }
  double progress() const;                                      // run length / window, in [0, 1]
  core::ImuMask mask() const { return mask_; }                  // sensors judged over the current run
  std::array<StillMean, core::kNumImuLocations> means() const;  // over the current run
  int window_frames() const { return window_frames_; }

 private:
  bool run_is_still(core::ImuMask mask) const;

  StillnessConfig cfg_;
  int window_frames_;
  std::deque<ResampledFrame> run_;
  core::ImuMask mask_ = 0;
};

}  // namespace ego4o::stream
