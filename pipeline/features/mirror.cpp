// Left/right mirroring of SMPL joint positions.
#include "pipeline/features/mirror.h"

#include <stdexcept>
#include <string>

#include "pipeline/core/skeleton.h"

namespace ego4o::features {

core::JointSeq mirror_joints(const core::JointSeq& joints) {
  if (joints.joints > core::kSmplJoints)
    throw std::invalid_argument("mirror_joints: " + std::to_string(joints.joints) + " joints, at most 24 supported");
  for (int j = 0; j < joints.joints; ++j)
    if (core::kSmplMirror[j] >= joints.joints)
      throw std::invalid_argument("mirror_joints: joint " + std::to_string(j) + " has no partner among " +
                                  std::to_string(joints.joints) + " joints");
  core::JointSeq out(joints.frames, joints.joints);
  for (int t = 0; t < joints.frames; ++t)
    for (int j = 0; j < joints.joints; ++j) {
      core::Vec3 p = joints.at(t, core::kSmplMirror[j]);
      p.x() = -p.x();
      out.at(t, j) = p;
    }
  return out;
}

}  // namespace ego4o::features
