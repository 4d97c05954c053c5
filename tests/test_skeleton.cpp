// SMPL skeleton tables and forward kinematics.
#include <catch2/catch.hpp>

#include "pipeline/core/skeleton.h"

using namespace ego4o::core;

TEST_CASE("SMPL tables are consistent", "[skeleton]") {
  for (int j = 1; j < kSmplJoints; ++j) CHECK(kSmplParents[j] < j);
  CHECK(kSmplParents[kLWrist] == kLElbow);
  CHECK(kSmplParents[kHead] == kNeck);
  CHECK(kSmplJointNames[kRShoulder] == "right_shoulder");
  for (int j = 0; j < kSmplJoints; ++j) CHECK(kSmplMirror[kSmplMirror[j]] == j);
  // Left-side joints have x > 0 at rest (the subject's left is +X).
  const auto rest = smpl_rest_positions(kSmplJoints);
  for (int j : {kLHip, kLKnee, kLAnkle, kLShoulder, kLElbow, kLWrist}) CHECK(rest[j].x() > 0.0);
  for (int j : {kRHip, kRKnee, kRAnkle, kRShoulder, kRElbow, kRWrist}) CHECK(rest[j].x() < 0.0);
}

TEST_CASE("neutral rest pose has adult proportions", "[skeleton]") {
  const auto rest = smpl_rest_positions(kBodyJoints);
  double min_y = 1e9;
  for (const auto& p : rest) min_y = std::min(min_y, p.y());
  CHECK(min_y == Approx(0.0).margin(1e-12));
  // smpl-skeleton.md: pelvis 0.9204 m above the lowest foot joint; head-to-foot 1.496 m.
  CHECK(rest[kPelvis].y() == Approx(0.9204).margin(5e-4));
  CHECK(rest[kHead].y() == Approx(1.496).margin(1e-3));
  CHECK((rest[kLWrist] - rest[kLElbow]).norm() == Approx(0.2494).margin(5e-4));
}

TEST_CASE("forward kinematics composes parent rotations", "[skeleton]") {
  std::vector<Mat3> local(kBodyJoints, Mat3::Identity());
  const Vec3 root(1.0, 0.9, -2.0);
  auto rest = smpl_forward_kinematics(local, root);
  CHECK(rest.p_world_m[0].isApprox(root));
  // Bend the left elbow 90 degrees about +Y: the forearm (elbow->wrist, along +X) turns to -Z.
  local[kLElbow] = rot_y(M_PI / 2);
  auto bent = smpl_forward_kinematics(local, root);
  const Vec3 forearm = bent.p_world_m[kLWrist] - bent.p_world_m[kLElbow];
  const Vec3 expected = rot_y(M_PI / 2) * kSmplRestOffsets[kLWrist];
  CHECK(forearm.isApprox(expected, 1e-12));
  CHECK(bent.R_world_bone[kLWrist].isApprox(rot_y(M_PI / 2), 1e-12));
  // Unaffected joints stay put; bone lengths are preserved.
  CHECK(bent.p_world_m[kRWrist].isApprox(rest.p_world_m[kRWrist]));
  CHECK(forearm.norm() == Approx(kSmplRestOffsets[kLWrist].norm()));
  // A root rotation rotates everything about the pelvis.
  local.assign(kBodyJoints, Mat3::Identity());
  local[0] = rot_y(0.7);
  auto turned = smpl_forward_kinematics(local, root);
  for (int j = 0; j < kBodyJoints; ++j) {
    CHECK((turned.p_world_m[j] - root).isApprox(rot_y(0.7) * (rest.p_world_m[j] - root), 1e-12));
  }
  // global_to_local inverts the composition.
  auto back = global_to_local(turned.R_world_bone, smpl_parents());
  for (int j = 0; j < kBodyJoints; ++j) CHECK(back[j].isApprox(local[j], 1e-12));
  CHECK_THROWS(smpl_parents(23));
}
