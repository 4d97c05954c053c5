// A sequence of joint positions (frames x joints), the common currency of data, models and metrics.
#pragma once

#include <cassert>
#include <string>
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

namespace ego4o::core {

// SMPL-22 motion after retargeting: global joint positions and global bone rotations, Y up, floor at
// y = 0, metres. R_world_bone is identity for every bone in the SMPL T-pose (conventions.md).
struct SmplMotion {
  double fps = 0.0;
  JointSeq joints;                 // frames x 22
  std::vector<Mat3> R_world_bone;  // frames * 22, row-major like joints.p_m
  std::string source;              // file it came from

  int frames() const { return joints.frames; }
  Mat3& rot(int t, int j) { return R_world_bone[static_cast<size_t>(t) * joints.joints + j]; }
  const Mat3& rot(int t, int j) const { return R_world_bone[static_cast<size_t>(t) * joints.joints + j]; }
};

}  // namespace ego4o::core
