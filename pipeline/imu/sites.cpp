// Sensor sites on the SMPL-22 bones and their world positions.
#include "pipeline/imu/sites.h"

#include <stdexcept>
#include <string>

#include "pipeline/core/skeleton.h"

namespace ego4o::imu {

const std::array<SensorSite, core::kNumImuLocations>& sensor_sites() {
  // Numbers and reasons in sites.h and docs/DATA.md "Sensor sites"; they are judgement calls for a
  // body of the SMPL neutral size (forearm 0.25 m, thigh 0.38 m), not measured vertices.
  static const std::array<SensorSite, core::kNumImuLocations> kSites = {{
      {core::kHead, -1, 0.0, core::Vec3(0.0, 0.06, 0.09)},
      {core::kLElbow, core::kLWrist, 0.88, core::Vec3(0.0, 0.03, 0.0)},
      {core::kRElbow, core::kRWrist, 0.88, core::Vec3(0.0, 0.03, 0.0)},
      {core::kLHip, core::kLKnee, 0.30, core::Vec3(0.02, 0.0, 0.07)},
      {core::kRHip, core::kRKnee, 0.30, core::Vec3(-0.02, 0.0, 0.07)},
  }};
  return kSites;
}

void check_motion(const core::SmplMotion& motion) {
  const std::string name = motion.source.empty() ? std::string("motion") : motion.source;
  if (!(motion.fps > 0.0)) throw std::invalid_argument(name + ": fps must be > 0");
  if (motion.joints.joints < core::kBodyJoints) {
    throw std::invalid_argument(name + ": IMU synthesis needs the 22 SMPL body joints, got " +
                                std::to_string(motion.joints.joints));
  }
  const size_t n = static_cast<size_t>(motion.joints.frames) * motion.joints.joints;
  if (motion.joints.p_m.size() != n || motion.R_world_bone.size() != n) {
    throw std::invalid_argument(name + ": joint positions or rotations do not cover frames x joints");
  }
}

core::Vec3 site_position(const SensorSite& site, const core::SmplMotion& motion, int t) {
  const core::Vec3& p_joint = motion.joints.at(t, site.bone_joint);
  core::Vec3 p = p_joint + motion.rot(t, site.bone_joint) * site.offset_bone_m;
  if (site.child_joint >= 0) p += site.along_bone * (motion.joints.at(t, site.child_joint) - p_joint);
  return p;
}

std::array<std::vector<core::Vec3>, core::kNumImuLocations> site_trajectories(const core::SmplMotion& motion) {
  check_motion(motion);
  std::array<std::vector<core::Vec3>, core::kNumImuLocations> out;
  for (int s = 0; s < core::kNumImuLocations; ++s) {
    out[s].resize(motion.frames());
    for (int t = 0; t < motion.frames(); ++t) out[s][t] = site_position(sensor_sites()[s], motion, t);
  }
  return out;
}

}  // namespace ego4o::imu
