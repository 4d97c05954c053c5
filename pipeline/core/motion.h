// A sequence of joint positions (frames x joints), the common currency of data, models and metrics.
#pragma once

#include <cassert>
#include <vector>

#include "pipeline/core/rotation.h"

namespace ego4o::core {

struct JointSeq {
  int frames = 0;
  int joints = 0;
  std::vector<Vec3> p_m;  // row-major: frame t, joint j at t * joints + j; metres

  JointSeq() = default;
  JointSeq(int num_frames, int num_joints)
      : frames(num_frames), joints(num_joints), p_m(static_cast<size_t>(num_frames) * num_joints, Vec3::Zero()) {}

  Vec3& at(int t, int j) {
    assert(t >= 0 && t < frames && j >= 0 && j < joints);
    return p_m[static_cast<size_t>(t) * joints + j];
  }
  const Vec3& at(int t, int j) const {
    assert(t >= 0 && t < frames && j >= 0 && j < joints);
    return p_m[static_cast<size_t>(t) * joints + j];
  }
};

}  // namespace ego4o::core
