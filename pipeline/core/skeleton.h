// SMPL 22/24-joint skeleton: names, parents, a neutral adult rest pose and forward kinematics.
#pragma once

#include <array>
#include <string_view>
#include <vector>

#include "pipeline/core/rotation.h"

namespace ego4o::core {

constexpr int kSmplJoints = 24;
constexpr int kBodyJoints = 22;  // HumanML3D subset: SMPL joints 0..21 (no hands)

enum Joint : int {
  kPelvis = 0,
  kLHip,
  kRHip,
  kSpine1,
  kLKnee,
  kRKnee,
  kSpine2,
  kLAnkle,
  kRAnkle,
  kSpine3,
  kLFoot,
  kRFoot,
  kNeck,
  kLCollar,
  kRCollar,
  kHead,
  kLShoulder,
  kRShoulder,
  kLElbow,
  kRElbow,
  kLWrist,
  kRWrist,
  kLHand,
  kRHand
};

// smpl-skeleton.md §1.
constexpr std::array<int, kSmplJoints> kSmplParents = {-1, 0, 0, 0,  1,  2,  3,  4,  5,  6,  7,  8,
                                                       9,  9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21};
extern const std::array<std::string_view, kSmplJoints> kSmplJointNames;

// Left/right mirror partner of each joint (itself for the spine).
extern const std::array<int, kSmplJoints> kSmplMirror;

// Parent-relative rest offsets in metres of the SMPL neutral template in T-pose (betas = 0;
// J_regressor * v_template), smpl-skeleton.md §2; index 0 holds the pelvis position. Y up, facing
// +Z, +X is the subject's left. The numbers are third-party and cross-checked there; they give a
// pelvis 0.920 m above the lowest foot joint and a head-to-foot span of 1.496 m.
extern const std::array<Vec3, kSmplJoints> kSmplRestOffsets;

// Forward kinematics over a parent table (parents[j] < j). Local rotations R_parent_joint;
// in a T-pose every local and global rotation is identity (conventions.md).
struct FkResult {
  std::vector<Vec3> p_world_m;     // global joint positions
  std::vector<Mat3> R_world_bone;  // global joint rotations
};

FkResult forward_kinematics(const std::vector<Mat3>& R_parent_joint, const Vec3& root_translation_m,
                            const std::vector<Vec3>& rest_offsets_m, const std::vector<int>& parents);

// Convenience: SMPL-24 (or the first 22) with the neutral rest offsets. The root translation is the
// pelvis position (the rest pelvis offset is replaced by it).
FkResult smpl_forward_kinematics(const std::vector<Mat3>& R_parent_joint, const Vec3& pelvis_world_m);

std::vector<int> smpl_parents(int num_joints = kBodyJoints);
std::vector<Vec3> smpl_rest_offsets(int num_joints = kBodyJoints);

// Rest-pose global joint positions with the lowest foot joint on the floor (y = 0).
std::vector<Vec3> smpl_rest_positions(int num_joints = kBodyJoints);

// Inverse of forward_kinematics for the rotations: local from global.
std::vector<Mat3> global_to_local(const std::vector<Mat3>& R_world_bone, const std::vector<int>& parents);

}  // namespace ego4o::core
