// StillnessDetector: per-sensor acceleration spread, peak rate and orientation spread over the trailing run.
#include "pipeline/stream/stillness.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace ego4o::stream {

namespace {

// Arithmetic mean of quaternions with their signs aligned to the first (q and -q are one rotation),
// normalised: TransPose's averaging, accurate for the small spreads of a held pose.
Quat mean_quat(const std::deque<ResampledFrame>& run, int loc) {
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  const Quat& ref = *run.front().sensors[loc].q_world_sensor;
  for (const auto& f : run) {
    const Quat& q = *f.sensors[loc].q_world_sensor;
    sum += (q.dot(ref) < 0 ? -1.0 : 1.0) * q.coeffs();
  }
  Quat m(sum(3), sum(0), sum(1), sum(2));  // coeffs() is (x, y, z, w)
  return m.normalized();
}

}  // namespace

void StillnessConfig::validate() const {
  auto fail = [](const std::string& field, const std::string& what) {
    throw std::invalid_argument("StillnessConfig." + field + ": " + what);
  };
  if (!(window_s > 0.0 && window_s <= 60.0)) fail("window_s", "must be in (0, 60]");
  if (!(acc_std_max_mps2 > 0.0)) fail("acc_std_max_mps2", "must be > 0");
  if (!(gyro_max_radps > 0.0)) fail("gyro_max_radps", "must be > 0");
  if (!(orientation_spread_max_rad > 0.0)) fail("orientation_spread_max_rad", "must be > 0");
  if (required_mask & ~core::kAllImus) fail("required_mask", "has bits beyond the five locations");
}

StillnessDetector::StillnessDetector(StillnessConfig cfg, int frame_rate_hz) : cfg_(cfg) {
  cfg_.validate();
  if (frame_rate_hz < 1) throw std::invalid_argument("StillnessDetector: frame_rate_hz must be >= 1");
  window_frames_ = std::max(2, static_cast<int>(std::lround(cfg_.window_s * frame_rate_hz)));
}

void StillnessDetector::reset() {
  run_.clear();
  mask_ = 0;
}

double StillnessDetector::progress() const {
  if (mask_ == 0) return 0.0;
  return std::min(1.0, static_cast<double>(run_.size()) / window_frames_);
}

bool StillnessDetector::run_is_still(core::ImuMask mask) const {
  for (const auto& f : run_) {
    for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
      const auto& s = f.sensors[loc];
      if ((mask & (1u << loc)) && (!s.present || !s.q_world_sensor)) return false;
    }
  }
  const double n = static_cast<double>(run_.size());
  for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
    if (!(mask & (1u << loc))) continue;
    Vec3 sum = Vec3::Zero(), sum2 = Vec3::Zero();
    for (const auto& f : run_) {
      const auto& s = f.sensors[loc];
      sum += s.acc_mps2;
      sum2 += s.acc_mps2.cwiseProduct(s.acc_mps2);
      if (s.gyro_radps && s.gyro_radps->norm() > cfg_.gyro_max_radps) return false;
    }
    const Vec3 mean = sum / n;
    const Vec3 var = (sum2 / n - mean.cwiseProduct(mean)).cwiseMax(0.0);
    if (var.maxCoeff() > cfg_.acc_std_max_mps2 * cfg_.acc_std_max_mps2) return false;
    const Quat qm = mean_quat(run_, loc);
    for (const auto& f : run_) {
      if (qm.angularDistance(*f.sensors[loc].q_world_sensor) > cfg_.orientation_spread_max_rad) return false;
    }
  }
  return true;
}

bool StillnessDetector::feed(const ResampledFrame& f) {
  run_.push_back(f);
  while (static_cast<int>(run_.size()) > window_frames_) run_.pop_front();
  // The sensors judged are those present now; a run needs every one of them in all its frames.
  core::ImuMask mask = 0;
  for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
    if (f.sensors[loc].present && f.sensors[loc].q_world_sensor) mask |= 1u << loc;
  }
  if (mask == 0 || (mask & cfg_.required_mask) != cfg_.required_mask) {
    reset();
    return false;
  }
  // Shrink from the old end until what is left is still (a single frame always is).
  while (!run_.empty() && !run_is_still(mask)) run_.pop_front();
  mask_ = run_.empty() ? 0 : mask;
  return still();
}

std::array<StillMean, core::kNumImuLocations> StillnessDetector::means() const {
  std::array<StillMean, core::kNumImuLocations> out{};
  if (run_.empty()) return out;
  for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
    if (!(mask_ & (1u << loc))) continue;
    StillMean& m = out[loc];
    m.valid = true;
    m.q_world_sensor = mean_quat(run_, loc);
    Vec3 sum = Vec3::Zero();
    for (const auto& f : run_) sum += f.sensors[loc].acc_mps2;
    m.acc_mps2 = sum / static_cast<double>(run_.size());
    m.acc_includes_gravity = run_.back().sensors[loc].acc_includes_gravity;
    m.sensor_id = run_.back().sensors[loc].sensor_id;
  }
  return out;
}

}  // namespace ego4o::stream
