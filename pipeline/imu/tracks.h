// ImuTracks: the five sensors' sampled free acceleration and orientation, with timestamps and dropouts.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "pipeline/core/imu_location.h"
#include "pipeline/core/rotation.h"

namespace ego4o::imu {

// One sensor's samples. All vectors have ImuTracks::frames entries.
struct SensorTrack {
  // The time the device stamped on sample k, ns from the clip's first frame. Nominally
  // s_to_ns(k / fps); the noise model adds timestamp jitter (the value stays that of the nominal
  // instant, so the stamp is what is wrong, as with a real device's clock).
  std::vector<int64_t> t_ns;
  std::vector<core::Vec3> acc_world_mps2;  // free acceleration (gravity removed), world frame
  std::vector<core::Mat3> R_world_sensor;  // sensor -> world
  // 1 = a sample, 0 = dropped or absent: then acc is zero and R is the all-zero matrix
  // (conventions.md "Missing sensors"), never identity.
  std::vector<uint8_t> valid;
};

struct ImuTracks {
  double fps = 0.0;  // nominal sample rate
  int frames = 0;
  std::array<SensorTrack, core::kNumImuLocations> sensor;  // ImuLocation order: H, LW, RW, LP, RP

  SensorTrack& operator[](core::ImuLocation l) { return sensor[core::index_of(l)]; }
  const SensorTrack& operator[](core::ImuLocation l) const { return sensor[core::index_of(l)]; }

  // All sensors valid, nominal timestamps, zero acceleration and identity orientation.
  static ImuTracks allocate(double fps, int frames);
};

// Nominal timestamp of sample k at `fps`.
int64_t nominal_t_ns(int k, double fps);

// Throws std::invalid_argument when sizes disagree, fps <= 0 or timestamps are not increasing.
void check_tracks(const ImuTracks& tracks);

// Marks a sample dropped: valid 0, zero acceleration, all-zero rotation.
void drop_sample(SensorTrack& track, int k);

// Sensors not in `present` become absent for the whole clip (zeros, valid 0).
void zero_absent(ImuTracks& tracks, core::ImuMask present);

// Rotates the world frame of every sensor about +Y by yaw_rad (acc and orientation; dropped samples
// stay zero). The dataset applies this together with the same yaw of the joints for a heading
// augmentation (conventions.md "Training data and augmentation").
void rotate_world_yaw(ImuTracks& tracks, double yaw_rad);

}  // namespace ego4o::imu
