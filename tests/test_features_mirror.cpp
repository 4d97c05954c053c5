// Mirroring of joint positions: negate x and swap left/right partners (humanml3d.md §1).
#include <catch2/catch.hpp>

#include "pipeline/core/skeleton.h"
#include "pipeline/features/mirror.h"

using namespace ego4o;

TEST_CASE("mirroring negates x, swaps partners and is an involution", "[features][mirror]") {
  core::JointSeq s(3, 22);
  for (int t = 0; t < 3; ++t)
    for (int j = 0; j < 22; ++j) s.at(t, j) = core::Vec3(0.1 * j + t, 0.01 * j - t, 0.3 * t - 0.02 * j);
  const auto m = features::mirror_joints(s);
  CHECK(m.frames == 3);
  CHECK(m.joints == 22);
  // The left hip (1) takes the right hip's (2) position with x negated; the spine stays in place.
  CHECK(m.at(1, core::kLHip)
            .isApprox(core::Vec3(-s.at(1, core::kRHip).x(), s.at(1, core::kRHip).y(), s.at(1, core::kRHip).z())));
  CHECK(m.at(2, core::kRWrist).x() == -s.at(2, core::kLWrist).x());
  CHECK(m.at(0, core::kSpine3).x() == -s.at(0, core::kSpine3).x());
  CHECK(m.at(0, core::kSpine3).y() == s.at(0, core::kSpine3).y());
  const auto mm = features::mirror_joints(m);
  for (size_t i = 0; i < s.p_m.size(); ++i) CHECK(mm.p_m[i] == s.p_m[i]);  // exactly

  // The SMPL rest pose is left/right symmetric up to the template's asymmetry: mirrored left hip ~ right hip.
  core::JointSeq rest(1, 22);
  const auto r = core::smpl_rest_positions(22);
  for (int j = 0; j < 22; ++j) rest.at(0, j) = r[j];
  const auto mr = features::mirror_joints(rest);
  CHECK(mr.at(0, core::kLHip).x() > 0);  // still on the subject's left (+X)

  CHECK_THROWS_AS(features::mirror_joints(core::JointSeq(1, 23)), std::invalid_argument);
  CHECK_THROWS_AS(features::mirror_joints(core::JointSeq(1, 52)), std::invalid_argument);
  CHECK_NOTHROW(features::mirror_joints(core::JointSeq(1, 24)));
}
