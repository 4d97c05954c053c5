// Where the simulated watch, phone and headset sit on the body: one point on each sensor's bone.
#pragma once

#include <array>
#include <vector>

#include "pipeline/core/imu_location.h"
#include "pipeline/core/motion.h"
#include "pipeline/core/rotation.h"

namespace ego4o::imu {

// A sensor site (conventions.md "IMUs, simulated and real"). The sensor reads the orientation of
// `bone_joint` (core::kImuBoneJoint; imu-synthesis.md §1: the sensor frame equals the bone frame).
// Its position is a point rigidly attached to that bone:
//   p_site = p[bone_joint] + along_bone * (p[child_joint] - p[bone_joint]) + R_world_bone * offset_bone_m
// The along-bone part uses the motion's own joint positions, so it scales with the subject; the
// offset is in the bone frame, whose axes are the SMPL T-pose world axes (R_world_bone = I in
// T-pose: +X subject's left, +Y up, +Z forward). References place the point on an SMPL mesh vertex;
// ego4o has no mesh (docs/DATA.md, "Sensor sites").
struct SensorSite {
  int bone_joint = 0;
  int child_joint = -1;     // -1: no along-bone part (the head is a leaf of SMPL-22)
  double along_bone = 0.0;  // fraction of the bone_joint -> child_joint vector
  core::Vec3 offset_bone_m = core::Vec3::Zero();
};

// The five sites in ImuLocation order (H, LW, RW, LP, RP):
//  H : head joint 15, offset (0, +0.06, +0.09) m: a headset/glasses 9 cm in front of and 6 cm above
//      the head joint, about eye level.
//  LW/RW: forearm (18 -> 20, 19 -> 21), 0.88 of elbow->wrist (a watch ~3 cm proximal of the wrist
//      joint on a 25 cm forearm), offset (0, +0.03, 0) m: the back of the wrist, which faces up in
//      the palms-down SMPL T-pose (half the wrist's thickness plus the watch case).
//  LP/RP: thigh (1 -> 4, 2 -> 5), 0.30 of hip->knee (a phone centred ~11 cm below the hip joint,
//      the upper third), offset (+-0.02, 0, +0.07) m: 7 cm in front of the femur, 2 cm outwards
//      (a front trouser pocket).
const std::array<SensorSite, core::kNumImuLocations>& sensor_sites();
inline const SensorSite& sensor_site(core::ImuLocation l) { return sensor_sites()[core::index_of(l)]; }

// The site's world position at frame t of a motion (metres).
core::Vec3 site_position(const SensorSite& site, const core::SmplMotion& motion, int t);

// Site positions over the whole motion, per location (frames each).
std::array<std::vector<core::Vec3>, core::kNumImuLocations> site_trajectories(const core::SmplMotion& motion);

// Throws std::invalid_argument unless the motion has >= 22 joints, rotations for every joint and
// frame, and fps > 0.
void check_motion(const core::SmplMotion& motion);

}  // namespace ego4o::imu
