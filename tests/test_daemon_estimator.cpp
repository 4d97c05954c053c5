// The estimator seam: KinematicEstimator's poses from tokens, the estimator table, and the wire form of a pose.
#include <catch2/catch.hpp>

#include <numbers>

#include "daemon/runtime/estimators.h"
#include "daemon/runtime/messages.h"
#include "pipeline/core/skeleton.h"
#include "pipeline/stream/calibration.h"
#include "pipeline/stream/estimator.h"
#include "pipeline/stream/tokenizer.h"

using namespace ego4o;
using core::Mat3;
using core::Vec3;

namespace {

// A token step from per-location bone rotations (nullopt = absent), all 4 frames equal, through the
// real Tokenizer so the layout is the one the pipeline produces.
stream::TokenStep make_step(int64_t step, const std::array<std::optional<Mat3>, core::kNumImuLocations>& R,
                            int64_t newest_t_ns = 123) {
  stream::Tokenizer tok;
  std::optional<stream::TokenStep> out;
  for (int k = 0; k < stream::kFramesPerToken; ++k) {
    stream::CalibratedFrame f;
    f.index = step * stream::kFramesPerToken + k;
    f.t_ns = f.index * 33'333'333;
    f.newest_sample_t_ns = newest_t_ns;
    for (int l = 0; l < core::kNumImuLocations; ++l) {
      if (!R[l]) continue;
      f.imus[l].present = true;
      f.imus[l].R_world_bone = *R[l];
    }
    out = tok.push(f);
  }
  REQUIRE(out);
  return *out;
}

std::array<std::optional<Mat3>, core::kNumImuLocations> all_sensors(const Mat3& R) {
  std::array<std::optional<Mat3>, core::kNumImuLocations> a;
  for (auto& x : a) x = R;
  return a;
}

}  // namespace

TEST_CASE("T-pose tokens give the rest pose standing on the floor", "[daemon][estimator]") {
  stream::KinematicEstimator est;
  const auto frames = est.push_step(make_step(10, all_sensors(Mat3::Identity()), 999));
  REQUIRE(frames.size() == 4);
  const auto rest = core::smpl_rest_positions(core::kBodyJoints);
  for (int k = 0; k < 4; ++k) {
    const auto& f = frames[k];
    CHECK(f.frame_index == 40 + k);
    CHECK(f.t_ns == 999);
    CHECK(f.active == core::kAllImus);
    CHECK(f.confidence == Approx(1.0f));
    for (int j = 0; j < core::kBodyJoints; ++j) {
      CHECK((f.p_world_m[j] - rest[j]).norm() < 1e-9);
      CHECK(f.q_local[j].angularDistance(core::Quat::Identity()) < 1e-9);
    }
    CHECK((f.root_m - rest[0]).norm() < 1e-12);
  }
}

TEST_CASE("a sensor's bone follows its orientation and its children move with it", "[daemon][estimator]") {
  stream::KinematicEstimator est;
  std::array<std::optional<Mat3>, core::kNumImuLocations> R{};
  const Mat3 down = core::rot_z(-std::numbers::pi / 2);  // left forearm from +X (T-pose) to -Y
  R[core::index_of(core::ImuLocation::LW)] = down;
  const auto f = est.push_step(make_step(0, R))[0];
  CHECK(f.active == 0b00010);
  CHECK(f.confidence == Approx(0.2f));
  const auto rest = core::smpl_rest_positions(core::kBodyJoints);
  // The elbow stays; the wrist hangs below it at the forearm's length.
  CHECK((f.p_world_m[core::kLElbow] - rest[core::kLElbow]).norm() < 1e-9);
  const double forearm = (rest[core::kLWrist] - rest[core::kLElbow]).norm();
  const Vec3 d = f.p_world_m[core::kLWrist] - f.p_world_m[core::kLElbow];
  CHECK(d.norm() == Approx(forearm));
  CHECK(d.normalized().y() == Approx(-1.0).margin(0.05));  // the rest forearm is nearly along +X
  // The elbow's local rotation is the sensor's (its parents are identity); the wrist's is identity.
  CHECK(core::quat_to_matrix(f.q_local[core::kLElbow]).isApprox(down, 1e-9));
  CHECK(f.q_local[core::kLWrist].angularDistance(core::Quat::Identity()) < 1e-9);
  // Nothing else moved.
  for (int j : {0, 1, 2, 15, 19, 21, 10, 11}) CHECK((f.p_world_m[j] - rest[j]).norm() < 1e-9);
}

TEST_CASE("a thigh sensor swings the whole leg; absent sensors leave the rest pose", "[daemon][estimator]") {
  stream::KinematicEstimator est;
  std::array<std::optional<Mat3>, core::kNumImuLocations> R{};
  R[core::index_of(core::ImuLocation::RP)] = core::rot_x(-std::numbers::pi / 2);  // right thigh forward (+Z)
  const auto f = est.push_step(make_step(0, R))[0];
  const auto rest = core::smpl_rest_positions(core::kBodyJoints);
  CHECK(f.p_world_m[core::kRKnee].z() > rest[core::kRKnee].z() + 0.3);
  CHECK(f.p_world_m[core::kRAnkle].z() > rest[core::kRAnkle].z() + 0.6);
  CHECK((f.p_world_m[core::kLKnee] - rest[core::kLKnee]).norm() < 1e-9);
  const auto none = est.push_step(make_step(1, {}))[0];
  CHECK(none.active == 0);
  CHECK(none.confidence == 0.0f);
  for (int j = 0; j < core::kBodyJoints; ++j) CHECK((none.p_world_m[j] - rest[j]).norm() < 1e-9);
}

TEST_CASE("step_bone_rotation decodes the token's 6D rows, zero when absent", "[daemon][estimator]") {
  const Mat3 R = core::rot_y(0.7) * core::rot_x(0.2);
  std::array<std::optional<Mat3>, core::kNumImuLocations> a{};
  a[0] = R;
  const auto s = make_step(0, a);
  CHECK(stream::step_bone_rotation(s, core::ImuLocation::H, 2).isApprox(R, 1e-6));  // float tokens
  CHECK(stream::step_bone_rotation(s, core::ImuLocation::LW, 0).isZero());
}

TEST_CASE("the estimator table builds known kinds and names the known ones otherwise", "[daemon][estimator]") {
  auto t = runtime::builtin_estimators();
  stream::EstimatorSpec spec;
  spec.kind = "kinematic";
  auto e = t.make(spec);
  REQUIRE(e);
  CHECK(e->name() == "kinematic");
  spec.kind = "capture";
  CHECK_THROWS_WITH(t.make(spec), Catch::Contains("capture") && Catch::Contains("known: kinematic"));
  t.add("capture", &runtime::make_kinematic_estimator, "stand-in");
  CHECK(t.make(spec)->name() == "kinematic");
  CHECK(t.known_kinds() == "kinematic, capture");
  CHECK_THROWS(t.add("x", nullptr, ""));
}

TEST_CASE("a pose frame's wire form: 22 or 24 joints, hands copied from the wrists", "[daemon][estimator]") {
  stream::KinematicEstimator est;
  std::array<std::optional<Mat3>, core::kNumImuLocations> R{};
  R[core::index_of(core::ImuLocation::RW)] = core::rot_y(0.5);
  auto f = est.push_step(make_step(3, R, 5'000))[1];
  f.frame_t_ns = 777;
  const auto p22 = runtime::to_pose_message(f, 22);
  CHECK(p22.num_joints() == 22);
  CHECK(p22.local_quat_wxyz_size() == 88);
  CHECK(p22.joint_positions_m_size() == 66);
  CHECK(p22.frame_index() == 13);
  CHECK(p22.frame_t_ns() == 777);
  CHECK(p22.t_ns() == 5'000);
  CHECK(p22.active_sensors() == 0b00100);
  CHECK(p22.active_modalities() == v1::MODALITY_IMU);
  CHECK(p22.root_translation_m().y() == Approx(f.root_m.y()));
  CHECK(p22.joint_positions_m(core::kRWrist * 3 + 2) == Approx(f.p_world_m[core::kRWrist].z()));
  const auto p24 = runtime::to_pose_message(f, 24);
  REQUIRE(p24.local_quat_wxyz_size() == 96);
  for (int i = 0; i < 4; ++i) {
    CHECK(p24.local_quat_wxyz(22 * 4 + i) == p24.local_quat_wxyz(core::kLWrist * 4 + i));
    CHECK(p24.local_quat_wxyz(23 * 4 + i) == p24.local_quat_wxyz(core::kRWrist * 4 + i));
  }
  // The right elbow carries the sensor rotation (w, x, y, z).
  CHECK(p24.local_quat_wxyz(core::kRElbow * 4 + 0) == Approx(std::cos(0.25)).margin(1e-6));
  CHECK(p24.local_quat_wxyz(core::kRElbow * 4 + 2) == Approx(std::sin(0.25)).margin(1e-6));
}

TEST_CASE("message_to_json keeps 64-bit integers as numbers and enums as names", "[daemon][estimator]") {
  v1::Event e;
  e.set_seq(12345678901234ULL);
  e.set_t_ns(-5);
  e.set_kind(v1::EVENT_KIND_SENSOR_LOST);
  e.set_location(v1::IMU_LOCATION_LW);
  e.set_message("LW absent");
  const auto j = runtime::message_to_json(e);
  CHECK(j["seq"].get<uint64_t>() == 12345678901234ULL);
  CHECK(j["t_ns"].get<int64_t>() == -5);
  CHECK(j["kind"] == "EVENT_KIND_SENSOR_LOST");
  CHECK(j["location"] == "IMU_LOCATION_LW");
  v1::Pose p;
  p.add_joint_positions_m(1.5f);
  p.add_joint_positions_m(-2.0f);
  const auto jp = runtime::message_to_json(p);
  REQUIRE(jp["joint_positions_m"].size() == 2);
  CHECK(jp["joint_positions_m"][1].get<double>() == Approx(-2.0));
  CHECK_FALSE(jp.contains("root_translation_m"));  // unset sub-message
}
