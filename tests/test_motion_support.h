// Test motions by forward kinematics on the SMPL rest skeleton (tests that need a body, its joints and its IMUs).
#pragma once

#include <functional>
#include <vector>

#include "pipeline/core/motion.h"
#include "pipeline/core/skeleton.h"

namespace ego4o::test {

// The default: the rest pose, pelvis at standing height.
struct FkPose {
  std::vector<core::Mat3> local = std::vector<core::Mat3>(core::kBodyJoints, core::Mat3::Identity());
  core::Vec3 pelvis_m = core::Vec3(0.0, 0.92, 0.0);
};

// frames samples at fps; pose(t_s) gives each frame's local rotations (parent -> joint) and pelvis position.
inline core::SmplMotion motion_by_fk(int frames, double fps, const std::function<FkPose(double t_s)>& pose) {
  core::SmplMotion m;
  m.fps = fps;
  m.joints = core::JointSeq(frames, core::kBodyJoints);
  m.R_world_bone.resize(static_cast<size_t>(frames) * core::kBodyJoints);
  for (int t = 0; t < frames; ++t) {
    const FkPose p = pose(t / fps);
    const auto fk = core::smpl_forward_kinematics(p.local, p.pelvis_m);
    for (int j = 0; j < core::kBodyJoints; ++j) {
      m.joints.at(t, j) = fk.p_world_m[j];
      m.rot(t, j) = fk.R_world_bone[j];
    }
  }
  return m;
}

}  // namespace ego4o::test
