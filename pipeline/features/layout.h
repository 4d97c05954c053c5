// Layout of the HumanML3D 263-d feature vector, its std-pooling groups and the 6-part split of the Ego4o VQ-VAE.
#pragma once

#include <array>
#include <cassert>
#include <cstddef>
#include <vector>

namespace ego4o::features {

constexpr int kFeatureDim = 263;
constexpr int kJoints = 22;  // HumanML3D body joints: SMPL 0..21

// humanml3d.md §5 (0-based, half-open ranges).
constexpr int kRootRotVel = 0;      // [0,1)     root yaw velocity, half-angle, rad/frame
constexpr int kRootLinVel = 1;      // [1,3)     root velocity x, z, m/frame, heading of frame t+1
constexpr int kRootY = 3;           // [3,4)     root height above the floor, m
constexpr int kRicBegin = 4;        // [4,67)    rotation-invariant positions of joints 1..21, m
constexpr int kRotBegin = 67;       // [67,193)  6D (first two columns) of the local rotations of joints 1..21
constexpr int kVelBegin = 193;      // [193,259) local velocities of joints 0..21, m/frame, heading of frame t
constexpr int kContactBegin = 259;  // [259,263) foot contacts 0/1
constexpr int kRootDims = 4;

constexpr int ric_index(int joint) { return kRicBegin + 3 * (joint - 1); }  // joint 1..21
constexpr int rot_index(int joint) { return kRotBegin + 6 * (joint - 1); }  // joint 1..21
constexpr int vel_index(int joint) { return kVelBegin + 3 * joint; }        // joint 0..21

// Contact channels 259..262 in order: L_ankle, L_foot, R_ankle, R_foot (humanml3d.md §5).
constexpr std::array<int, 4> kContactJoints = {7, 10, 8, 11};

// The seven groups whose per-dimension std HumanML3D replaces by the group mean (humanml3d.md §9).
struct IndexRange {
  int begin;
  int end;
};
constexpr std::array<IndexRange, 7> kStdGroups = {{{0, 1}, {1, 3}, {3, 4}, {4, 67}, {67, 193}, {193, 259}, {259, 263}}};

// A sequence of feature rows (rows x 263, row-major, float32 like the reference output).
struct FeatureSeq {
  int rows = 0;
  std::vector<float> data;

  FeatureSeq() = default;
  explicit FeatureSeq(int num_rows) : rows(num_rows), data(static_cast<std::size_t>(num_rows) * kFeatureDim, 0.f) {}

  float* row(int t) {
    assert(t >= 0 && t < rows);
    return data.data() + static_cast<std::size_t>(t) * kFeatureDim;
  }
  const float* row(int t) const {
    assert(t >= 0 && t < rows);
    return data.data() + static_cast<std::size_t>(t) * kFeatureDim;
  }
  float& at(int t, int d) { return row(t)[d]; }
  float at(int t, int d) const { return row(t)[d]; }
};

// Six body parts = the six IMU slots (conventions.md "Body parts = IMU slots"; ego4o-code.md §1).
constexpr int kNumParts = 6;
enum Part : int { kPartRoot = 0, kPartHead, kPartLeftArm, kPartRightArm, kPartLeftLeg, kPartRightLeg };
constexpr std::array<int, kNumParts> kPartDims = {7, 60, 48, 48, 50, 50};
// SMPL joints of each part (the root part holds joint 0 through the root block and vel(0)).
extern const std::array<std::vector<int>, kNumParts> kPartJoints;

// Feature indices of a part, in the order the Ego4o VQ-VAE feeds them to the part's encoder
// (VQVAE_limb_hml.partSeg in EOM/models/ego_omni_mocap/vqvae/vqvae.py): root = [0,1,2,3, 193,194,195];
// every other part = for each joint in list order [ric(3), rot(6), vel(3)], then for the legs their two
// contacts. The index *sets* are the table of ego4o-code.md §1; each of the 263 indices occurs exactly once.
const std::vector<int>& part_indices(int part);

// Per-part copies of a feature sequence: parts[k] is rows x kPartDims[k], row-major.
std::array<std::vector<float>, kNumParts> split_parts(const FeatureSeq& features);
// Inverse of split_parts. Throws std::invalid_argument when a part's size is not rows x kPartDims[k].
FeatureSeq merge_parts(const std::array<std::vector<float>, kNumParts>& parts, int rows);

}  // namespace ego4o::features
