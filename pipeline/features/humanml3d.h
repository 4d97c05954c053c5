// HumanML3D 263-d motion features from joint positions (process_file) and back (recover_from_ric/rot).
#pragma once

#include <array>

#include "pipeline/core/motion.h"
#include "pipeline/core/rotation.h"
#include "pipeline/features/layout.h"

namespace ego4o::features {

// Foot-contact threshold on the squared per-frame displacement, m² (humanml3d.md §4). conventions.md keeps
// this value at 30 fps, as the Ego4o code does, although it was tuned for 20 fps.
constexpr double kDefaultContactThreshold_m2 = 0.002;

// Kinematic chains of paramUtil.t2m_kinematic_chain, in the reference's order (humanml3d.md §2).
constexpr std::array<std::array<int, 6>, 5> kChains = {{
    {0, 2, 5, 8, 11, -1},     // right leg
    {0, 1, 4, 7, 10, -1},     // left leg
    {0, 3, 6, 9, 12, 15},     // spine, head
    {9, 14, 17, 19, 21, -1},  // right arm
    {9, 13, 16, 18, 20, -1},  // left arm
}};

// Unit rest directions of each bone (t2m_raw_offsets), indexed by child joint; row 0 is zero.
const std::array<core::Vec3, kJoints>& raw_offsets();
// Frame 0 of subject 000021, joints 0..21 (m), the source of the target skeleton; embedded copy of
// rows 0..21 of tmr/skeleton_example_h3d.npy.
const std::array<core::Vec3, kJoints>& target_skeleton_joints_m();
// tgt_offsets = raw direction x bone length of target_skeleton_joints_m() (float32-rounded like the
// reference's tensor); row 0 is zero.
const std::array<core::Vec3, kJoints>& target_offsets_m();

// What canonicalize() applied, so that the same alignment can be applied to IMU data. For a point p in
// the input frame: p_canon = R_canon_world * (scale * p - offset_m). This is exact for the root; the other
// joints additionally get the target bone lengths when the uniform skeleton is on. Directions and
// rotations transform by R_canon_world alone (the per-window alignment of conventions.md, which the
// Ego4o code applies to joints, accelerations and left-multiplies into sensor rotations).
struct CanonicalTransform {
  double scale = 1.0;                                 // uniform-skeleton scale of the root trajectory (1 without it)
  core::Vec3 offset_m = core::Vec3::Zero();           // (frame-0 root x, floor y, frame-0 root z) after scaling
  core::Quat q_canon_world = core::Quat::Identity();  // yaw turning frame 0's facing to +Z

  core::Mat3 R_canon_world() const { return q_canon_world.toRotationMatrix(); }
  core::Vec3 point(const core::Vec3& p_m) const { return q_canon_world * (scale * p_m - offset_m); }
  core::Vec3 direction(const core::Vec3& v) const { return q_canon_world * v; }
  core::Mat3 rotation(const core::Mat3& R_world_x) const { return R_canon_world() * R_world_x; }
};

struct Canonical {
  core::JointSeq joints;  // T x 22, HumanML3D's global_positions
  CanonicalTransform transform;
};

struct FeatureParams {
  double contact_threshold_m2 = kDefaultContactThreshold_m2;
  bool uniform_skeleton = true;  // process_file step 1 (retarget to the target bone lengths)
};

// process_file step 1: keeps every bone's direction and the frame-0 leg-length scale of the root path,
// replaces the bone lengths by the target skeleton's (humanml3d.md §3.1). Input: T x >= 22 joints (the first
// 22 are used). `scale_out` receives scale_rt.
core::JointSeq uniform_skeleton(const core::JointSeq& joints, double* scale_out = nullptr);

// process_file steps 1-4: uniform skeleton (optional), floor, XZ origin of frame 0's root, frame 0 facing +Z
// (correct hip order). Throws std::invalid_argument for fewer than 1 frame or 22 joints.
Canonical canonicalize(const core::JointSeq& joints, bool uniform_skeleton = true);

// process_file steps 5-6 and the feature assembly on already canonical joints (T x 22, T >= 2): returns
// (T-1) x 263 with every quirk of humanml3d.md §8 (hip-swapped smoothed IK facing, root_quat[0] = identity).
FeatureSeq features_from_canonical_joints(const core::JointSeq& canonical,
                                          double contact_threshold_m2 = kDefaultContactThreshold_m2);

// recover_from_ric: features (N x 263) -> N x 22 global joints (root path integrated from the velocities,
// starting at x = z = 0).
core::JointSeq recover_from_ric(const FeatureSeq& features);
// recover_from_rot: forward kinematics of the 6D local rotations on the target skeleton, root path as above.
core::JointSeq recover_from_rot(const FeatureSeq& features);

struct Extraction {
  FeatureSeq features;  // (T-1) x 263
  Canonical canonical;  // the T x 22 joints the features describe and the alignment applied
};

// process_file(positions, threshold). Stateless apart from its parameters; safe to share between threads.
class FeatureExtractor {
 public:
  explicit FeatureExtractor(FeatureParams params = {}) : params_(params) {}
  Extraction extract(const core::JointSeq& joints) const;
  FeatureSeq operator()(const core::JointSeq& joints) const { return extract(joints).features; }
  const FeatureParams& params() const { return params_; }

 private:
  FeatureParams params_;
};

inline FeatureSeq extract_features(const core::JointSeq& joints, const FeatureParams& params = {}) {
  return FeatureExtractor(params)(joints);
}

}  // namespace ego4o::features
