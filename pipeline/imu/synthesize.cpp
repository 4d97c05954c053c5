// IMU synthesis: second differences of the sensor sites' positions and the bones' global rotations.
#include "pipeline/imu/synthesize.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pipeline/imu/sites.h"

namespace ego4o::imu {

int stencil_frames(double fps) {
  if (!(fps > 0.0)) throw std::invalid_argument("stencil_frames: fps must be > 0");
  return std::max(1, static_cast<int>(std::lround(fps / 15.0)));
}

core::Vec3 stencil_acceleration(const std::vector<core::Vec3>& p_m, double fps, int n, int t) {
  const int T = static_cast<int>(p_m.size());
  if (T < 3) return core::Vec3::Zero();
  // The end frames have no symmetric stencil; they repeat their neighbour's one-frame value.
  t = std::clamp(t, 1, T - 2);
  const int m = std::min({n, t, T - 1 - t});
  const double inv_h = fps / m;
  return (p_m[t - m] - 2.0 * p_m[t] + p_m[t + m]) * (inv_h * inv_h);
}

std::vector<core::Vec3> stencil_acceleration(const std::vector<core::Vec3>& p_m, double fps, int n) {
  if (n < 1) throw std::invalid_argument("stencil_acceleration: stencil must span >= 1 frame");
  std::vector<core::Vec3> a(p_m.size());
  for (int t = 0; t < static_cast<int>(p_m.size()); ++t) a[t] = stencil_acceleration(p_m, fps, n, t);
  return a;
}

ImuTracks synthesize(const core::SmplMotion& motion, const SynthesisOptions& options) {
  check_motion(motion);
  const int n = options.stencil_frames > 0 ? options.stencil_frames : stencil_frames(motion.fps);
  const auto p_site = site_trajectories(motion);
  ImuTracks out = ImuTracks::allocate(motion.fps, motion.frames());
  for (int s = 0; s < core::kNumImuLocations; ++s) {
    auto& tr = out.sensor[s];
    tr.acc_world_mps2 = stencil_acceleration(p_site[s], motion.fps, n);
    const int bone = sensor_sites()[s].bone_joint;
    for (int t = 0; t < motion.frames(); ++t) tr.R_world_sensor[t] = motion.rot(t, bone);
  }
  return out;
}

}  // namespace ego4o::imu
