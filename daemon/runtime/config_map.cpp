// Mapping daemon config sections onto ResamplerConfig, CalibrationConfig, TokenizerConfig and EstimatorSpec.
#include "daemon/runtime/config_map.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "pipeline/core/skeleton.h"

namespace ego4o::runtime {

core::ImuMask mask_of_codes(const std::vector<std::string>& codes) {
  core::ImuMask m = 0;
  for (const auto& c : codes) {
    const auto loc = core::parse_imu_location(c);
    if (!loc) throw std::invalid_argument("unknown sensor location '" + c + "' (H, LW, RW, LP, RP)");
    m |= 1u << core::index_of(*loc);
  }
  return m;
}

std::string codes_of_mask(core::ImuMask m) {
  std::string s;
  for (int i = 0; i < core::kNumImuLocations; ++i) {
    if (!(m & (1u << i))) continue;
    if (!s.empty()) s += ',';
    s += core::kImuLocationCodes[i];
  }
  return s;
}

stream::ResamplerConfig resampler_config(const daemon::DaemonConfig& c) {
  stream::ResamplerConfig r;
  r.frame_rate_hz = static_cast<int>(std::lround(c.stream.model_rate_hz));
  r.max_latency_s = c.stream.max_latency_s;
  r.stale_after_s = c.stream.stale_after_s;
  r.max_backlog_frames = c.stream.max_backlog_frames;
  r.validate();
  return r;
}

stream::CalibrationConfig calibration_config(const daemon::DaemonConfig& c) {
  const auto& k = c.stream.calibration;
  stream::CalibrationConfig cal;
  cal.stillness.window_s = k.window_s;
  cal.stillness.acc_std_max_mps2 = k.acc_std_max_mps2;
  cal.stillness.gyro_max_radps = k.gyro_max_radps;
  cal.stillness.orientation_spread_max_rad = k.orientation_spread_max_rad;
  cal.stillness.required_mask = mask_of_codes(k.required);
  cal.timeout_s = k.timeout_s;
  if (k.pose == "npose") {
    // Arms down along the body: the shoulders turn the arms from +-X to -Y (conventions.md: +X is
    // the subject's left), every other bone as in the T-pose.
    std::vector<core::Mat3> local(core::kBodyJoints, core::Mat3::Identity());
    local[core::kLShoulder] = core::rot_z(-std::numbers::pi / 2);
    local[core::kRShoulder] = core::rot_z(std::numbers::pi / 2);
    cal.R_world_bone_pose = stream::calibration_pose_bones(local);
  } else if (k.pose != "tpose") {
    throw std::invalid_argument("stream.calibration.pose must be tpose or npose");
  }
  const auto heading = core::parse_imu_location(k.heading_sensor);
  if (!heading) throw std::invalid_argument("stream.calibration.heading_sensor: unknown location " + k.heading_sensor);
  cal.heading_sensor = *heading;
  if (k.device_world_up.size() == 3) {
    cal.device_world_up = core::Vec3(k.device_world_up[0], k.device_world_up[1], k.device_world_up[2]).normalized();
  }
  cal.snap_up_to_axis_deg = k.snap_up_to_axis_deg;
  cal.remove_acc_bias = k.remove_acc_bias;
  cal.gravity_mps2 = k.gravity_mps2;
  cal.validate();
  return cal;
}

// Nothing in it is a daemon key: the token layout and scale are the model's (conventions.md "Tokens"); the
// window length is the estimator's (stream.window_tokens, estimator_spec).
stream::TokenizerConfig tokenizer_config(const daemon::DaemonConfig&) {
  stream::TokenizerConfig t;
  t.validate();
  return t;
}

stream::EstimatorSpec estimator_spec(const daemon::DaemonConfig& c) {
  stream::EstimatorSpec s;
  s.kind = c.model.kind;
  s.model_dir = c.model.dir;
  s.threads = c.model.threads;
  s.frame_rate_hz = static_cast<int>(std::lround(c.stream.model_rate_hz));
  s.window_tokens = c.stream.window_tokens;
  s.incremental = c.model.incremental;
  s.decoding = c.model.decoding;
  return s;
}

}  // namespace ego4o::runtime
