// The sensor noise model (docs/DATA.md "IMU noise model"): draws, per-sample steps, whole clips.
#include "pipeline/imu/noise.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "pipeline/imu/specific_force.h"

namespace ego4o::imu {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kStandardGravity_mps2 = 9.80665;  // datasheets' g, for ug -> m/s^2

// Sub-stream ids within a sensor's seed.
enum Stream : uint64_t { kDraw = 0, kAccWhite, kAccWalk, kOriWhite, kOriSlow, kDrop, kJitter };
constexpr uint64_t kHeadingStream = 0xEAD;

uint64_t sensor_stream(uint64_t clip_seed, core::ImuLocation loc, Stream s) {
  return mix_seed(mix_seed(clip_seed, 16 + static_cast<uint64_t>(loc)), s);
}

void require(bool ok, const char* field, const std::string& what) {
  if (!ok) throw std::invalid_argument(std::string("NoiseConfig.") + field + " " + what);
}

}  // namespace

void NoiseConfig::validate() const {
  auto nonneg = [](double v, const char* f) {
    require(v >= 0.0 && std::isfinite(v), f, "must be a finite number >= 0");
  };
  nonneg(acc_noise_density_ug_rthz, "acc_noise_density_ug_rthz");
  nonneg(acc_bias_min_mps2, "acc_bias_min_mps2");
  nonneg(acc_bias_max_mps2, "acc_bias_max_mps2");
  require(acc_bias_min_mps2 <= acc_bias_max_mps2, "acc_bias_min_mps2", "must be <= acc_bias_max_mps2");
  nonneg(acc_bias_walk_mps2_rts, "acc_bias_walk_mps2_rts");
  nonneg(ori_white_deg, "ori_white_deg");
  nonneg(ori_error_deg, "ori_error_deg");
  require(ori_error_tau_s > 0.0, "ori_error_tau_s", "must be > 0");
  nonneg(yaw_drift_min_deg_min, "yaw_drift_min_deg_min");
  nonneg(yaw_drift_max_deg_min, "yaw_drift_max_deg_min");
  require(yaw_drift_min_deg_min <= yaw_drift_max_deg_min, "yaw_drift_min_deg_min", "must be <= yaw_drift_max_deg_min");
  nonneg(mount_max_deg, "mount_max_deg");
  require(mount_max_deg <= 180.0, "mount_max_deg", "must be <= 180");
  nonneg(heading_max_deg, "heading_max_deg");
  require(heading_max_deg <= 180.0, "heading_max_deg", "must be <= 180");
  nonneg(timestamp_jitter_ms, "timestamp_jitter_ms");
  require(drop_prob >= 0.0 && drop_prob <= 1.0, "drop_prob", "must be in [0, 1]");
  nonneg(drop_burst_rate_hz, "drop_burst_rate_hz");
  nonneg(drop_burst_min_s, "drop_burst_min_s");
  nonneg(drop_burst_max_s, "drop_burst_max_s");
  require(drop_burst_min_s <= drop_burst_max_s, "drop_burst_min_s", "must be <= drop_burst_max_s");
}

NoiseConfig load_noise_config(core::ConfigReader& r) {
  NoiseConfig c;
  r.get("enabled", c.enabled);
  r.get("acc_noise_density_ug_rthz", c.acc_noise_density_ug_rthz);
  r.get("acc_bias_min_mps2", c.acc_bias_min_mps2);
  r.get("acc_bias_max_mps2", c.acc_bias_max_mps2);
  r.get("acc_bias_walk_mps2_rts", c.acc_bias_walk_mps2_rts);
  r.get("ori_white_deg", c.ori_white_deg);
  r.get("ori_error_deg", c.ori_error_deg);
  r.get("ori_error_tau_s", c.ori_error_tau_s);
  r.get("yaw_drift_min_deg_min", c.yaw_drift_min_deg_min);
  r.get("yaw_drift_max_deg_min", c.yaw_drift_max_deg_min);
  r.get("mount_max_deg", c.mount_max_deg);
  r.get("heading_max_deg", c.heading_max_deg);
  r.get("timestamp_jitter_ms", c.timestamp_jitter_ms);
  r.get("drop_prob", c.drop_prob);
  r.get("drop_burst_rate_hz", c.drop_burst_rate_hz);
  r.get("drop_burst_min_s", c.drop_burst_min_s);
  r.get("drop_burst_max_s", c.drop_burst_max_s);
  r.finish();
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    // Name the key in the file: the field name follows "NoiseConfig.".
    std::string msg = e.what();
    const auto dot = msg.find('.');
    const auto space = msg.find(' ');
    const std::string key = msg.substr(dot + 1, space - dot - 1);
    r.fail(key, msg.substr(space + 1));
  }
  return c;
}

SensorNoise::SensorNoise(const NoiseConfig& config, uint64_t clip_seed, core::ImuLocation location,
                         double sample_rate_hz)
    : cfg_(config),
      rng_acc_white_(sensor_stream(clip_seed, location, kAccWhite)),
      rng_acc_walk_(sensor_stream(clip_seed, location, kAccWalk)),
      rng_ori_white_(sensor_stream(clip_seed, location, kOriWhite)),
      rng_ori_slow_(sensor_stream(clip_seed, location, kOriSlow)),
      rng_drop_(sensor_stream(clip_seed, location, kDrop)),
      rng_jitter_(sensor_stream(clip_seed, location, kJitter)) {
  cfg_.validate();
  if (!(sample_rate_hz > 0.0)) throw std::invalid_argument("SensorNoise: sample rate must be > 0");
  // White noise over the band the device's low-pass filter passes, taken as rate / 2.
  acc_sigma_mps2_ = cfg_.acc_noise_density_ug_rthz * 1e-6 * kStandardGravity_mps2 * std::sqrt(sample_rate_hz / 2.0);
  jitter_max_s_ = 0.45 / sample_rate_hz;

  // Per-clip draws: always the same number, in the same order, whatever the magnitudes.
  Rng d(sensor_stream(clip_seed, location, kDraw));
  const core::Vec3 mount_axis = d.unit_vector();
  const double mount_angle = d.uniform() * cfg_.mount_max_deg * kDeg;
  const core::Vec3 bias_dir = d.unit_vector();
  const double bias_mag = d.uniform(cfg_.acc_bias_min_mps2, cfg_.acc_bias_max_mps2);
  const double yaw_sign = d.uniform() < 0.5 ? -1.0 : 1.0;
  const double yaw_rate = d.uniform(cfg_.yaw_drift_min_deg_min, cfg_.yaw_drift_max_deg_min) * kDeg / 60.0;
  draw_.R_bone_sensor = core::axis_angle_to_matrix(mount_axis * mount_angle);
  draw_.acc_bias_mps2 = bias_dir * bias_mag;
  draw_.yaw_drift_radps = yaw_sign * yaw_rate;
  Rng h(mix_seed(clip_seed, kHeadingStream));
  draw_.heading_rad = h.uniform(-1.0, 1.0) * cfg_.heading_max_deg * kDeg;

  bias_mps2_ = draw_.acc_bias_mps2;
  // The slow orientation error starts from its stationary distribution: a clip is any stretch of a
  // session, not only the seconds after calibration.
  if (cfg_.ori_error_deg > 0.0) slow_err_rad_ = rng_ori_slow_.normal3() * (cfg_.ori_error_deg * kDeg);
}

NoisySample SensorNoise::step(const core::Vec3& acc_world_mps2, const core::Mat3& R_world_bone, double dt_s) {
  NoisySample out;
  if (!cfg_.enabled) {
    out.R_world_sensor = R_world_bone;
    out.acc_world_mps2 = acc_world_mps2;
    out.f_sensor_mps2 = free_to_specific_force(acc_world_mps2, R_world_bone);
    return out;
  }
  dt_s = std::max(dt_s, 0.0);
  time_s_ += dt_s;

  // Slow states.
  if (cfg_.acc_bias_walk_mps2_rts > 0.0 && dt_s > 0.0) {
    bias_mps2_ += rng_acc_walk_.normal3() * (cfg_.acc_bias_walk_mps2_rts * std::sqrt(dt_s));
  }
  if (cfg_.ori_error_deg > 0.0 && dt_s > 0.0) {
    const double phi = std::exp(-dt_s / cfg_.ori_error_tau_s);
    slow_err_rad_ =
        phi * slow_err_rad_ + rng_ori_slow_.normal3() * (std::sqrt(1.0 - phi * phi) * cfg_.ori_error_deg * kDeg);
  }
  yaw_rad_ += draw_.yaw_drift_radps * dt_s;

  // Orientation: the physical sensor frame, then the filter's error in the world frame.
  const core::Mat3 R_world_sensor_true = R_world_bone * draw_.R_bone_sensor;
  core::Mat3 R_err = core::rot_y(draw_.heading_rad + yaw_rad_) * core::axis_angle_to_matrix(slow_err_rad_);
  if (cfg_.ori_white_deg > 0.0)
    R_err = R_err * core::axis_angle_to_matrix(rng_ori_white_.normal3() * (cfg_.ori_white_deg * kDeg));
  out.R_world_sensor = R_err * R_world_sensor_true;

  // Accelerometer: measured in the physical frame, turned back to the world with the reported
  // orientation, so orientation errors leak gravity into the free acceleration as they do live.
  core::Vec3 f = free_to_specific_force(acc_world_mps2, R_world_sensor_true) + bias_mps2_;
  if (acc_sigma_mps2_ > 0.0) f += rng_acc_white_.normal3() * acc_sigma_mps2_;
  out.f_sensor_mps2 = f;
  out.acc_world_mps2 = specific_force_to_free(f, out.R_world_sensor);

  // Timing and loss.
  if (cfg_.timestamp_jitter_ms > 0.0) {
    const double j = std::clamp(rng_jitter_.normal() * cfg_.timestamp_jitter_ms * 1e-3, -jitter_max_s_, jitter_max_s_);
    out.t_offset_ns = static_cast<int64_t>(std::llround(j * 1e9));
  }
  const double u_burst = rng_drop_.uniform();
  const double u_len = rng_drop_.uniform();
  const double u_single = rng_drop_.uniform();
  if (time_s_ < burst_end_s_) {
    out.valid = false;
  } else if (cfg_.drop_burst_rate_hz > 0.0 && u_burst < -std::expm1(-cfg_.drop_burst_rate_hz * dt_s)) {
    burst_end_s_ = time_s_ + cfg_.drop_burst_min_s + u_len * (cfg_.drop_burst_max_s - cfg_.drop_burst_min_s);
    out.valid = false;
  } else if (u_single < cfg_.drop_prob) {
    out.valid = false;
  }
  return out;
}

void apply_noise(ImuTracks& tracks, const NoiseConfig& config, uint64_t seed) {
  if (!config.enabled) return;
  check_tracks(tracks);
  for (int s = 0; s < core::kNumImuLocations; ++s) {
    SensorTrack& tr = tracks.sensor[s];
    SensorNoise noise(config, seed, static_cast<core::ImuLocation>(s), tracks.fps);
    int64_t prev_true_ns = 0;
    int64_t prev_stamp_ns = 0;
    for (int k = 0; k < tracks.frames; ++k) {
      const int64_t true_ns = tr.t_ns[k];
      const double dt_s = k == 0 ? 0.0 : static_cast<double>(true_ns - prev_true_ns) * 1e-9;
      prev_true_ns = true_ns;
      const bool was_valid = tr.valid[k] != 0;
      const NoisySample out = noise.step(was_valid ? tr.acc_world_mps2[k] : core::Vec3::Zero(),
                                         was_valid ? tr.R_world_sensor[k] : core::Mat3::Identity(), dt_s);
      int64_t stamp = true_ns + out.t_offset_ns;
      if (k > 0) stamp = std::max(stamp, prev_stamp_ns + 1);  // stamps stay increasing
      tr.t_ns[k] = stamp;
      prev_stamp_ns = stamp;
      if (!was_valid || !out.valid) {
        drop_sample(tr, k);
        continue;
      }
      tr.acc_world_mps2[k] = out.acc_world_mps2;
      tr.R_world_sensor[k] = out.R_world_sensor;
    }
  }
}

}  // namespace ego4o::imu
