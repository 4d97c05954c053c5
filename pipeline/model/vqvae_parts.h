// The six body parts of the part-aware VQ-VAE and their HumanML3D 263-d feature indices (no libtorch).
#pragma once

#include <array>
#include <string_view>
#include <vector>

namespace ego4o::model {

constexpr int kFeatureDim = 263;
constexpr int kNumParts = 6;
constexpr int kNumJoints = 22;

// Part k = IMU slot k (conventions.md "Body parts = IMU slots"): root, head (+ spine), left arm,
// right arm, left leg (+ left contacts), right leg (+ right contacts).
constexpr std::array<std::string_view, kNumParts> kPartNames = {"root",      "head",     "left_arm",
                                                                "right_arm", "left_leg", "right_leg"};

// SMPL joints of each part (ego4o-code.md §1). The root part holds joint 0 only.
const std::vector<int>& part_joints(int part);

// Feature indices of one part, in the Ego4o code's order: the ric positions of its joints, then their
// 6D rotations, then their local velocities, then (legs) the part's two foot contacts; the root part is
// [0, 4) + vel(0). Generated from the joint lists with humanml3d.md §5; each of the 263 appears in
// exactly one part. Deliberately independent of pipeline/features (the brief keeps the modules apart).
const std::vector<int>& part_feature_indices(int part);

// The dims per part: {7, 60, 48, 48, 50, 50}.
std::vector<int> part_dims();

// HumanML3D layout helpers (humanml3d.md §5), first index of a block.
constexpr int ric_index(int joint) { return 4 + 3 * (joint - 1); }   // joint 1..21
constexpr int rot_index(int joint) { return 67 + 6 * (joint - 1); }  // joint 1..21
constexpr int vel_index(int joint) { return 193 + 3 * joint; }       // joint 0..21

}  // namespace ego4o::model
