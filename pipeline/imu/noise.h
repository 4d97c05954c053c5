// The sensor noise model: per-clip draws from a seed and per-sample noise, batch or one sample at a time.
#pragma once

#include <cstdint>

#include "pipeline/core/config.h"
#include "pipeline/core/imu_location.h"
#include "pipeline/core/rotation.h"
#include "pipeline/imu/rng.h"
#include "pipeline/imu/tracks.h"

namespace ego4o::imu {

// What a consumer 6-axis IMU with an on-board or host fusion filter gets wrong, after a T-pose
// calibration. Defaults and their sources: docs/DATA.md "IMU noise model". Every magnitude may be
// set to 0 to switch that source off; `enabled = false` switches the whole model off.
struct NoiseConfig {
  bool enabled = true;

  // Accelerometer, added to the specific force in the sensor frame.
  double acc_noise_density_ug_rthz = 150.0;  // white noise, ug/sqrt(Hz); per-sample std = density * sqrt(rate / 2)
  double acc_bias_min_mps2 = 0.05;           // per-clip bias: |b| uniform in [min, max], direction uniform
  double acc_bias_max_mps2 = 0.20;
  double acc_bias_walk_mps2_rts = 0.002;  // bias random walk, m/s^2 per sqrt(s), per axis

  // Orientation error of the fused estimate, R_reported = R_err * R_world_bone * R_bone_sensor with
  // R_err = Ry(heading + yaw drift) * Exp(slow error) * Exp(white jitter), all in the world frame.
  double ori_white_deg = 0.2;          // per-sample jitter, std per axis
  double ori_error_deg = 1.0;          // slow error (gyro bias left over by the filter), stationary std per axis
  double ori_error_tau_s = 30.0;       // its correlation time (first-order Gauss-Markov)
  double yaw_drift_min_deg_min = 1.0;  // per-sensor constant yaw drift rate, |rate| uniform in [min, max], random sign
  double yaw_drift_max_deg_min = 6.0;
  double mount_max_deg = 5.0;  // per-sensor mounting rotation: uniform axis, angle uniform in [0, max]
  // A yaw of all sensors' world frame, uniform in [-max, max], one per clip. Off by default: a live
  // system fixes the heading at calibration (conventions.md), and a heading of the whole scene (joints
  // too) is the dataset's augmentation (rotate_world_yaw), not sensor noise.
  double heading_max_deg = 0.0;

  // Timing.
  double timestamp_jitter_ms = 1.0;  // std of the stamp error, clamped to +-0.45 sample periods
  double drop_prob = 0.005;          // isolated dropped samples, probability per sample
  double drop_burst_rate_hz = 0.05;  // bursts of dropped samples: starts per second
  double drop_burst_min_s = 0.05;    // burst length uniform in [min, max]
  double drop_burst_max_s = 0.30;

  static NoiseConfig off() {
    NoiseConfig c;
    c.enabled = false;
    return c;
  }
  // Throws std::invalid_argument naming the first bad field (negative magnitudes, min > max, ...).
  void validate() const;
};

// Fills a NoiseConfig from a YAML mapping whose keys are the field names above (all optional);
// errors name the file, line and key.
NoiseConfig load_noise_config(core::ConfigReader& reader);

// The per-clip constants of one sensor.
struct SensorNoiseDraw {
  core::Mat3 R_bone_sensor = core::Mat3::Identity();  // mounting rotation
  core::Vec3 acc_bias_mps2 = core::Vec3::Zero();      // initial accelerometer bias, sensor frame
  double yaw_drift_radps = 0.0;
  double heading_rad = 0.0;  // the same for every sensor of a clip
};

// One sample as the device would report it.
struct NoisySample {
  core::Vec3 f_sensor_mps2 = core::Vec3::Zero();       // raw specific force, sensor frame
  core::Mat3 R_world_sensor = core::Mat3::Identity();  // reported orientation
  core::Vec3 acc_world_mps2 = core::Vec3::Zero();      // specific_force_to_free(f, R), as a driver computes it
  int64_t t_offset_ns = 0;                             // stamp error to add to the sample's true time
  bool valid = true;                                   // false: the sample is lost
};

// Noise state of one sensor of one clip. Streaming use (the simulated wearer): construct one per
// sensor with the clip seed and the device rate, then call step() once per sample. apply_noise()
// is exactly this loop over a clip, so live and batch noise agree for a seed.
class SensorNoise {
 public:
  SensorNoise(const NoiseConfig& config, uint64_t clip_seed, core::ImuLocation location, double sample_rate_hz);

  const SensorNoiseDraw& draw() const { return draw_; }
  double time_s() const { return time_s_; }

  // acc_world_mps2: true free acceleration of the site; R_world_bone: true bone orientation; dt_s:
  // time since the previous sample (0 for the first). Advances the slow states by dt_s first.
  NoisySample step(const core::Vec3& acc_world_mps2, const core::Mat3& R_world_bone, double dt_s);

 private:
  NoiseConfig cfg_;
  SensorNoiseDraw draw_;
  double acc_sigma_mps2_ = 0.0;
  double jitter_max_s_ = 0.0;
  Rng rng_acc_white_, rng_acc_walk_, rng_ori_white_, rng_ori_slow_, rng_drop_, rng_jitter_;
  core::Vec3 bias_mps2_ = core::Vec3::Zero();
  core::Vec3 slow_err_rad_ = core::Vec3::Zero();
  double yaw_rad_ = 0.0;
  double time_s_ = 0.0;
  double burst_end_s_ = -1.0;
};

// Applies the model to a whole clip in place, deterministic for (config, seed, tracks). Sample k of a
// sensor advances its state by t_ns[k] - t_ns[k-1]; a lost sample becomes dropped (valid 0, zeros),
// an already dropped one stays so; timestamps get the jitter. With config.enabled == false the
// tracks are left untouched.
void apply_noise(ImuTracks& tracks, const NoiseConfig& config, uint64_t seed);

}  // namespace ego4o::imu
