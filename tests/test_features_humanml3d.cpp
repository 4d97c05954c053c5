// HumanML3D 263-d features on synthetic motion: canonicalisation, invariances, quirks, recovery round trips.
#include <catch2/catch.hpp>
#include <cmath>

#include "pipeline/core/metrics.h"
#include "pipeline/core/skeleton.h"
#include "pipeline/features/humanml3d.h"

using namespace ego4o;
using core::Mat3;
using core::Quat;
using core::Vec3;
using features::FeatureSeq;

namespace {

// A turning, walking SMPL body with arms lowered and swinging, T frames (SMPL neutral bone lengths).
core::JointSeq synthetic_walk(int T, double yaw0 = 0.3) {
  core::JointSeq s(T, 22);
  for (int t = 0; t < T; ++t) {
    const double ph = 0.25 * t;
    std::vector<Mat3> local(22, Mat3::Identity());
    const double yaw = yaw0 + 0.01 * t;
    local[core::kPelvis] = core::rot_y(yaw);
    local[core::kSpine1] = core::rot_y(0.15 * std::sin(ph));  // torso twist against the hips
    local[core::kLHip] = core::rot_x(0.4 * std::sin(ph));
    local[core::kRHip] = core::rot_x(-0.4 * std::sin(ph));
    local[core::kLKnee] = core::rot_x(0.5 + 0.4 * std::sin(ph + 1));
    local[core::kRKnee] = core::rot_x(0.5 - 0.4 * std::sin(ph + 1));
    local[core::kLShoulder] = core::rot_z(-1.2) * core::rot_x(0.3 * std::sin(ph));
    local[core::kRShoulder] = core::rot_z(1.2) * core::rot_x(-0.3 * std::sin(ph));
    local[core::kLElbow] = core::rot_y(-0.3);
    local[core::kRElbow] = core::rot_y(0.3);
    const Vec3 pelvis(0.4 + 0.03 * t * std::sin(yaw), 0.95 + 0.02 * std::sin(2 * ph), -1.0 + 0.03 * t * std::cos(yaw));
    const auto fk = core::smpl_forward_kinematics(local, pelvis);
    for (int j = 0; j < 22; ++j) s.at(t, j) = fk.p_world_m[j];
  }
  return s;
}

core::JointSeq rigid(const core::JointSeq& s, const Mat3& R, const Vec3& shift, double scale = 1.0) {
  core::JointSeq o = s;
  for (auto& p : o.p_m) p = R * (scale * p) + shift;
  return o;
}

double max_abs_diff(const FeatureSeq& a, const FeatureSeq& b, int begin = 0, int end = features::kFeatureDim) {
  REQUIRE(a.rows == b.rows);
  double m = 0;
  for (int t = 0; t < a.rows; ++t)
    for (int d = begin; d < end; ++d) m = std::max(m, std::abs(double(a.at(t, d)) - b.at(t, d)));
  return m;
}

double max_joint_diff(const core::JointSeq& a, const core::JointSeq& b, int frames) {
  double m = 0;
  for (int t = 0; t < frames; ++t)
    for (int j = 0; j < 22; ++j) m = std::max(m, (a.at(t, j) - b.at(t, j)).cwiseAbs().maxCoeff());
  return m;
}

}  // namespace

TEST_CASE("target skeleton has the §2 lengths and raw directions", "[features][hml]") {
  const double expected[22] = {0,        0.103074, 0.109883, 0.131568, 0.393623, 0.390188, 0.143190, 0.432433,
                               0.425643, 0.057365, 0.143382, 0.149419, 0.219360, 0.137487, 0.143383, 0.103039,
                               0.131614, 0.122984, 0.256840, 0.263092, 0.266012, 0.269876};
  for (int j = 1; j < 22; ++j) {
    INFO("joint " << j);
    CHECK(features::target_offsets_m()[j].norm() == Approx(expected[j]).margin(1e-6));
    CHECK(features::target_offsets_m()[j].normalized().isApprox(features::raw_offsets()[j]));
  }
}

TEST_CASE("canonicalize: floor, origin, facing +Z, target bone lengths, transform", "[features][hml]") {
  const auto walk = synthetic_walk(50);
  const auto c = features::canonicalize(walk);
  const auto& P = c.joints;
  double min_y = 1e9;
  for (const auto& p : P.p_m) min_y = std::min(min_y, p.y());
  CHECK(min_y == Approx(0).margin(1e-12));
  CHECK(P.at(0, 0).x() == Approx(0).margin(1e-12));
  CHECK(P.at(0, 0).z() == Approx(0).margin(1e-12));
  const Vec3 across = (P.at(0, 2) - P.at(0, 1)) + (P.at(0, 17) - P.at(0, 16));
  const Vec3 fwd = Vec3::UnitY().cross(across).normalized();
  CHECK(fwd.isApprox(Vec3::UnitZ(), 1e-12));
  for (int t : {0, 17, 49})
    for (int j = 1; j < 22; ++j)
      CHECK((P.at(t, j) - P.at(t, core::kSmplParents[j])).norm() ==
            Approx(features::target_offsets_m()[j].norm()).epsilon(1e-12));
  // The transform maps the input root path onto the canonical root path, and is a pure yaw.
  for (int t : {0, 25, 49}) CHECK(c.transform.point(walk.at(t, 0)).isApprox(P.at(t, 0), 1e-12));
  CHECK(std::abs(c.transform.q_canon_world.x()) < 1e-12);
  CHECK(std::abs(c.transform.q_canon_world.z()) < 1e-12);
  CHECK(c.transform.R_canon_world().isApprox(c.transform.q_canon_world.toRotationMatrix()));
  // Without the uniform skeleton the transform is rigid for every joint.
  const auto r = features::canonicalize(walk, false);
  CHECK(r.transform.scale == 1.0);
  for (int j = 0; j < 22; ++j) CHECK(r.transform.point(walk.at(31, j)).isApprox(r.joints.at(31, j), 1e-12));
  CHECK_THROWS_AS(features::canonicalize(core::JointSeq(5, 21)), std::invalid_argument);
}

TEST_CASE("features are invariant to yaw, translation and scale of the input", "[features][hml]") {
  const auto walk = synthetic_walk(60);
  const auto f = features::extract_features(walk);
  REQUIRE(f.rows == 59);
  const auto g = features::extract_features(rigid(walk, core::rot_y(2.1), Vec3(3.0, 0.4, -7.0)));
  CHECK(max_abs_diff(f, g) < 1e-5);
  const auto h = features::extract_features(rigid(walk, core::rot_y(-0.7), Vec3(0, 0.1, 0), 1.17));
  CHECK(max_abs_diff(f, h) < 1e-5);
  // A roll is not removed: the features must change.
  const auto k = features::extract_features(rigid(walk, core::rot_x(0.2), Vec3::Zero()));
  CHECK(max_abs_diff(f, k) > 1e-2);
}

TEST_CASE("recover_from_ric and recover_from_rot give back the canonical joints", "[features][hml]") {
  const auto e = features::FeatureExtractor().extract(synthetic_walk(80));
  const auto ric = features::recover_from_ric(e.features);
  const auto rot = features::recover_from_rot(e.features);
  REQUIRE(ric.frames == 79);
  REQUIRE(rot.frames == 79);
  const double d_ric = max_joint_diff(ric, e.canonical.joints, 79);
  const double d_rot = max_joint_diff(rot, e.canonical.joints, 79);
  INFO("ric " << d_ric << " rot " << d_rot);
  CHECK(d_ric < 1e-5);
  CHECK(d_rot < 1e-5);
}

TEST_CASE("IK facing keeps the hip swap, root_quat[0] = identity and sigma-20 nearest smoothing", "[features][hml]") {
  // A static, torso-twisted pose whose yaw jumps by 90 degrees at frame 30.
  std::vector<Mat3> local(22, Mat3::Identity());
  local[core::kSpine1] = core::rot_y(0.5);
  local[core::kLShoulder] = core::rot_z(-1.0);
  local[core::kRShoulder] = core::rot_z(1.0);
  const auto pose = core::smpl_forward_kinematics(local, Vec3(0, 0.95, 0)).p_world_m;
  const int T = 100;
  core::JointSeq s(T, 22);
  for (int t = 0; t < T; ++t)
    for (int j = 0; j < 22; ++j) s.at(t, j) = core::rot_y(t < 30 ? 0.0 : M_PI / 2) * pose[j];
  const auto e = features::FeatureExtractor().extract(s);
  const auto& P = e.canonical.joints;

  // Independent filter: weights exp(-k^2 / (2 * 20^2)), |k| <= 80, edges repeated.
  auto fwd_raw = [&](int t, bool swapped) {
    const Vec3 hips = swapped ? P.at(t, 1) - P.at(t, 2) : P.at(t, 2) - P.at(t, 1);
    const Vec3 across = (hips + (P.at(t, 17) - P.at(t, 16))).normalized();
    return Vec3(Vec3::UnitY().cross(across));
  };
  auto heading = [&](int t, bool swapped) {
    Vec3 acc = Vec3::Zero();
    double wsum = 0;
    for (int k = -80; k <= 80; ++k) {
      const double w = std::exp(-k * k / 800.0);
      acc += w * fwd_raw(std::clamp(t + k, 0, T - 1), swapped);
      wsum += w;
    }
    return core::quat_between((acc / wsum).normalized(), Vec3::UnitZ());
  };
  auto ric = [&](int t, int j) {
    const int i = features::ric_index(j);
    return Vec3(e.features.at(t, i), e.features.at(t, i + 1), e.features.at(t, i + 2));
  };
  auto local_xz = [&](int t, int j) { return Vec3(P.at(t, j) - Vec3(P.at(t, 0).x(), 0, P.at(t, 0).z())); };
  for (int t : {1, 29, 30, 45, 98}) {
    INFO("row " << t);
    const Vec3 expected = heading(t, true) * local_xz(t, core::kLWrist);
    const Vec3 correct_order = heading(t, false) * local_xz(t, core::kLWrist);
    CHECK((ric(t, core::kLWrist) - expected).norm() < 2e-6);
    CHECK((ric(t, core::kLWrist) - correct_order).norm() > 1e-3);  // the swap matters for a twisted torso
  }
  // Row 0 is not rotated at all (root_quat[0] = identity), and f0 of row 0 carries the spike.
  CHECK((ric(0, core::kLWrist) - local_xz(0, core::kLWrist)).norm() < 1e-6);
  const Quat r1 = heading(1, true);
  CHECK(e.features.at(0, features::kRootRotVel) == Approx(std::asin(r1.y())).margin(1e-6));
  CHECK(std::abs(e.features.at(0, features::kRootRotVel)) > 0.05);
}

TEST_CASE("foot contacts use the squared displacement per frame and the given threshold", "[features][hml]") {
  const auto rest = core::smpl_rest_positions(22);
  core::JointSeq s(4, 22);
  for (int t = 0; t < 4; ++t)
    for (int j = 0; j < 22; ++j) s.at(t, j) = rest[j];
  // Move the left foot (10) by 0.05 m per frame from frame 1 on: 0.0025 m² per frame.
  for (int t = 2; t < 4; ++t) s.at(t, core::kLFoot).z() += 0.05 * (t - 1);
  const auto f = features::features_from_canonical_joints(s);
  CHECK(f.at(0, 259) == 1.f);
  CHECK(f.at(0, 260) == 1.f);
  CHECK(f.at(1, 260) == 0.f);
  CHECK(f.at(2, 260) == 0.f);
  CHECK(f.at(2, 259) == 1.f);
  CHECK(f.at(2, 261) == 1.f);
  CHECK(f.at(2, 262) == 1.f);
  const auto g = features::features_from_canonical_joints(s, 0.003);
  CHECK(g.at(1, 260) == 1.f);
  features::FeatureParams params;
  params.contact_threshold_m2 = 0.003;
  CHECK(features::FeatureExtractor(params)(s).at(1, 260) == 1.f);
  CHECK_THROWS_AS(features::features_from_canonical_joints(core::JointSeq(1, 22)), std::invalid_argument);
}
