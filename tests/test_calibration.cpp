// Calibration: stillness detection, T-pose and N-pose solving with known mountings in an arbitrary device world.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "pipeline/core/skeleton.h"
#include "pipeline/stream/calibration.h"

using namespace ego4o;
using namespace ego4o::stream;
using core::ImuLocation;
using core::Mat3;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
const Vec3 kGravityM(0.0, -9.81, 0.0);

Mat3 random_rotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  Quat q(n(rng), n(rng), n(rng), n(rng));
  return core::quat_to_matrix(q.normalized());
}

Mat3 small_rotation(std::mt19937& rng, double sigma_rad) {
  std::normal_distribution<double> n(0, sigma_rad);
  return core::axis_angle_to_matrix(Vec3(n(rng), n(rng), n(rng)));
}

// Simulated wearer + sensors: each sensor is strapped to its bone with a fixed mounting R_bone_sensor
// and reports in a device world G that is an arbitrary rotation of the model world M.
struct Rig {
  Mat3 R_GM;                                        // device world from model world
  std::array<Mat3, core::kNumImuLocations> R_BS;    // bone from sensor (the mounting)
  std::array<Vec3, core::kNumImuLocations> bias_S;  // accelerometer bias, sensor frame
  core::ImuMask worn = core::kAllImus;
  bool free_acc = false;  // report free acceleration in G instead of specific force

  SensorFrame read(int loc, const Mat3& R_MB, const Vec3& a_M, const Mat3& jitter = Mat3::Identity()) const {
    SensorFrame f;
    f.present = true;
    f.interpolated = true;
    f.sensor_id = 100 + loc;
    const Mat3 R_GS = R_GM * R_MB * jitter * R_BS[loc];
    f.q_world_sensor = core::matrix_to_quat(R_GS);
    if (free_acc) {
      f.acc_includes_gravity = false;
      f.acc_mps2 = R_GM * a_M;
    } else {
      f.acc_mps2 = R_GS.transpose() * (R_GM * (a_M - kGravityM)) + bias_S[loc];
    }
    f.gyro_radps = Vec3::Zero();
    return f;
  }

  ResampledFrame frame(int64_t k, const std::array<Mat3, core::kNumImuLocations>& R_MB,
                       const std::array<Vec3, core::kNumImuLocations>& a_M, std::mt19937* noise = nullptr) const {
    ResampledFrame fr;
    fr.index = k;
    fr.t_ns = k * 33'333'333;
    for (int i = 0; i < core::kNumImuLocations; ++i) {
      if (!(worn & (1u << i))) continue;
      fr.sensors[i] = read(i, R_MB[i], a_M[i], noise ? small_rotation(*noise, 0.15 * kDeg) : Mat3::Identity());
      if (noise) {
        std::normal_distribution<double> n(0, 0.02);
        fr.sensors[i].acc_mps2 += Vec3(n(*noise), n(*noise), n(*noise));
        fr.sensors[i].gyro_radps = Vec3(n(*noise), n(*noise), n(*noise));
      }
      fr.sensors[i].newest_t_ns = fr.t_ns;
    }
    return fr;
  }
};

// An arbitrary device world (any tilt and heading) or a Z-up one with any heading (as ENU fusion
// filters keep). Accelerometer biases up to `bias` m/s² per axis.
Rig make_rig(uint32_t seed, bool z_up_world = false, double bias = 0.05) {
  std::mt19937 rng(seed);
  Rig r;
  std::uniform_real_distribution<double> yaw(-kPi, kPi);
  r.R_GM = z_up_world ? core::rot_z(yaw(rng)) * core::rot_x(90 * kDeg) : random_rotation(rng);
  for (int i = 0; i < core::kNumImuLocations; ++i) {
    r.R_BS[i] = random_rotation(rng);
    std::uniform_real_distribution<double> b(-bias, bias);
    r.bias_S[i] = Vec3(b(rng), b(rng), b(rng));
  }
  // The head sensor (a headset) has its +Z axis along the face's forward, up to pitch and roll:
  // R_bone_sensor * z_sensor stays in the bone's Y-Z plane with a positive Z.
  r.R_BS[0] = core::rot_x(25 * kDeg) * core::rot_z(40 * kDeg);
  return r;
}

std::array<Vec3, core::kNumImuLocations> zero_acc() {
  std::array<Vec3, core::kNumImuLocations> a;
  a.fill(Vec3::Zero());
  return a;
}

// Feeds `seconds` of the held pose (with noise) after `moving_s` of motion; returns the event.
Calibrator::Event calibrate(Calibrator& cal, const Rig& rig, const std::array<Mat3, core::kNumImuLocations>& pose,
                            int64_t& k, double moving_s = 1.0, double seconds = 4.0) {
  std::mt19937 rng(99);
  cal.request();
  Calibrator::Event last;
  for (int i = 0; i < static_cast<int>(moving_s * 30); ++i, ++k) {
    std::array<Mat3, core::kNumImuLocations> R;
    for (auto& m : R) m = random_rotation(rng);
    auto ev = cal.feed(rig.frame(k, R, zero_acc(), &rng));
    REQUIRE(ev.outcome == Calibrator::Outcome::kNone);  // never calibrates while moving
  }
  for (int i = 0; i < static_cast<int>(seconds * 30); ++i, ++k) {
    auto ev = cal.feed(rig.frame(k, pose, zero_acc(), &rng));
    if (ev.outcome != Calibrator::Outcome::kNone) return ev;
  }
  return last;
}

// After calibration, random poses and accelerations must come back as the ground truth.
void check_recovers(const Calibration& c, const Rig& rig, double* max_rot_deg, double* max_acc) {
  std::mt19937 rng(1234);
  std::uniform_real_distribution<double> ua(-5, 5);
  *max_rot_deg = 0;
  *max_acc = 0;
  for (int trial = 0; trial < 200; ++trial) {
    for (int i = 0; i < core::kNumImuLocations; ++i) {
      if (!(rig.worn & (1u << i))) continue;
      const Mat3 R_MB = random_rotation(rng);
      const Vec3 a_M(ua(rng), ua(rng), ua(rng));
      const CalibratedImu out = c.apply(static_cast<ImuLocation>(i), rig.read(i, R_MB, a_M));
      REQUIRE(out.present);
      *max_rot_deg = std::max(*max_rot_deg, core::rotation_angle_between(out.R_world_bone, R_MB) / kDeg);
      *max_acc = std::max(*max_acc, (out.acc_world_mps2 - a_M).norm());
    }
  }
}

}  // namespace

TEST_CASE("stillness needs every present sensor quiet for the whole window", "[calibration][stillness]") {
  Rig rig = make_rig(1);
  StillnessConfig sc;
  sc.window_s = 3.0;
  StillnessDetector det(sc, 30);
  CHECK(det.window_frames() == 90);
  std::mt19937 rng(5);
  auto pose = CalibrationConfig::identity_pose();
  int64_t k = 0;
  for (int i = 0; i < 89; ++i) CHECK_FALSE(det.feed(rig.frame(k++, pose, zero_acc(), &rng)));
  CHECK(det.progress() == Approx(89.0 / 90));
  CHECK(det.feed(rig.frame(k++, pose, zero_acc(), &rng)));
  CHECK(det.mask() == core::kAllImus);
  // One wrist turns by 10 degrees: the run restarts from after the motion.
  auto moved = pose;
  moved[1] = core::rot_y(10 * kDeg);
  CHECK_FALSE(det.feed(rig.frame(k++, moved, zero_acc(), &rng)));
  CHECK(det.progress() < 0.05);  // the run is the moved frame alone
  for (int i = 0; i < 88; ++i) CHECK_FALSE(det.feed(rig.frame(k++, moved, zero_acc(), &rng)));
  CHECK(det.feed(rig.frame(k++, moved, zero_acc(), &rng)));
  // An acceleration burst (the orientation unchanged) breaks it too.
  auto acc = zero_acc();
  acc[3] = Vec3(0, 3.0, 0);
  CHECK_FALSE(det.feed(rig.frame(k++, moved, acc, &rng)));
  // A gyro spike alone also does.
  for (int i = 0; i < 90; ++i) det.feed(rig.frame(k++, moved, zero_acc(), &rng));
  CHECK(det.still());
  auto f = rig.frame(k++, moved, zero_acc(), &rng);
  f.sensors[2].gyro_radps = Vec3(0, 0, 1.0);
  CHECK_FALSE(det.feed(f));
  // The means are those of the still run: the orientation of the held pose.
  for (int i = 0; i < 95; ++i) det.feed(rig.frame(k++, moved, zero_acc(), &rng));
  const auto means = det.means();
  REQUIRE(means[1].valid);
  const Mat3 R_true = rig.R_GM * moved[1] * rig.R_BS[1];
  CHECK(core::rotation_angle_between(core::quat_to_matrix(means[1].q_world_sensor), R_true) < 0.1 * kDeg);
  // Sensors outside required_mask's demands: a missing required sensor means never still.
  sc.required_mask = 1u << 4;
  StillnessDetector need_rp(sc, 30);
  Rig no_rp = rig;
  no_rp.worn = 0b01111;
  for (int i = 0; i < 120; ++i) CHECK_FALSE(need_rp.feed(no_rp.frame(i, pose, zero_acc(), &rng)));
}

TEST_CASE("T-pose calibration recovers bone orientations and free acceleration in an arbitrary device world",
          "[calibration]") {
  for (uint32_t seed : {11u, 12u, 13u, 14u}) {
    // Seeds 13, 14: a Z-up device world (snapped) with biases of 0.2 m/s² per axis.
    const bool z_up = seed >= 13;
    const Rig rig = make_rig(seed, z_up, z_up ? 0.2 : 0.05);
    if (z_up) CHECK((rig.R_GM * Vec3::UnitY() - Vec3::UnitZ()).norm() < 1e-12);
    CalibrationConfig cfg;
    Calibrator cal(cfg, 30);
    CHECK_FALSE(cal.has_calibration());
    int64_t k = 0;
    const auto ev = calibrate(cal, rig, CalibrationConfig::identity_pose(), k);
    INFO(ev.message);
    REQUIRE(ev.outcome == Calibrator::Outcome::kCalibrated);
    CHECK(ev.message.find("heading from H") != std::string::npos);
    const Calibration& c = cal.calibration();
    CHECK(c.calibrated_mask() == core::kAllImus);
    CHECK(c.heading_sensor() == ImuLocation::H);
    CHECK(c.sensor(ImuLocation::LP).sensor_id == 103);
    // The model world is recovered: R_model_device = R_GM^T.
    CHECK(core::rotation_angle_between(c.sensor(ImuLocation::H).R_model_device, rig.R_GM.transpose()) < 0.5 * kDeg);
    double rot_deg, acc;
    check_recovers(c, rig, &rot_deg, &acc);
    INFO("seed " << seed << ": max bone error " << rot_deg << " deg, max acc error " << acc << " m/s²");
    CHECK(rot_deg < 1.0);
    CHECK(acc < 0.15);  // bias removed (0.15 m/s² per axis before), up to the noise of the still window
    CHECK_FALSE(cal.pending());
  }
}

TEST_CASE("an N-pose calibrates with its own bone rotations, not as a T-pose", "[calibration]") {
  // Arms down (shoulders 75 deg about Z), head pitched, hips flexed: bones far from identity.
  std::vector<Mat3> locals(core::kBodyJoints, Mat3::Identity());
  locals[core::kLShoulder] = core::rot_z(-75 * kDeg);
  locals[core::kRShoulder] = core::rot_z(75 * kDeg);
  locals[core::kLElbow] = core::rot_y(20 * kDeg);
  locals[core::kHead] = core::rot_x(15 * kDeg);
  locals[core::kLHip] = core::rot_x(-20 * kDeg);
  locals[core::kRHip] = core::rot_x(-10 * kDeg);
  const auto npose = calibration_pose_bones(locals);
  CHECK(core::rotation_angle_between(npose[1], Mat3::Identity()) > 70 * kDeg);  // LW forearm

  const Rig rig = make_rig(21);
  CalibrationConfig cfg;
  cfg.R_world_bone_pose = npose;
  Calibrator cal(cfg, 30);
  int64_t k = 0;
  REQUIRE(calibrate(cal, rig, npose, k).outcome == Calibrator::Outcome::kCalibrated);
  double rot_deg, acc;
  check_recovers(cal.calibration(), rig, &rot_deg, &acc);
  INFO("N-pose: max bone error " << rot_deg << " deg");
  CHECK(rot_deg < 1.0);

  // The same data read as a T-pose is badly wrong: the test can tell the two apart.
  Calibrator wrong(CalibrationConfig{}, 30);
  k = 0;
  REQUIRE(calibrate(wrong, rig, npose, k).outcome == Calibrator::Outcome::kCalibrated);
  check_recovers(wrong.calibration(), rig, &rot_deg, &acc);
  CHECK(rot_deg > 30.0);
  CHECK_THROWS_AS(calibration_pose_bones(std::vector<Mat3>(5)), std::invalid_argument);
}

TEST_CASE("without a head sensor the heading comes from the first sensor's known forward axis", "[calibration]") {
  Rig rig = make_rig(31);
  rig.worn = 0b11110;  // no head
  CalibrationConfig cfg;
  // The user says which axis of the LW sensor runs along the forearm's +Z (forward in the T-pose).
  cfg.forward_axis_sensor[1] = rig.R_BS[1].transpose() * Vec3::UnitZ();
  Calibrator cal(cfg, 30);
  int64_t k = 0;
  const auto ev = calibrate(cal, rig, CalibrationConfig::identity_pose(), k);
  REQUIRE(ev.outcome == Calibrator::Outcome::kCalibrated);
  CHECK(cal.calibration().heading_sensor() == ImuLocation::LW);
  CHECK_FALSE(cal.calibration().calibrated(ImuLocation::H));
  double rot_deg, acc;
  check_recovers(cal.calibration(), rig, &rot_deg, &acc);
  CHECK(rot_deg < 1.0);
  // A wrong forward axis turns the whole world about Y: the bones come out yawed.
  cfg.forward_axis_sensor[1] = rig.R_BS[1].transpose() * Vec3::UnitX();
  Calibrator off(cfg, 30);
  k = 0;
  REQUIRE(calibrate(off, rig, CalibrationConfig::identity_pose(), k).outcome == Calibrator::Outcome::kCalibrated);
  check_recovers(off.calibration(), rig, &rot_deg, &acc);
  CHECK(rot_deg > 45.0);
}

TEST_CASE("free-acceleration sensors need the device up axis; errors are reported, not thrown", "[calibration]") {
  Rig rig = make_rig(41);
  rig.free_acc = true;
  CalibrationConfig cfg;
  Calibrator cal(cfg, 30);
  int64_t k = 0;
  const auto ev = calibrate(cal, rig, CalibrationConfig::identity_pose(), k);
  CHECK(ev.outcome == Calibrator::Outcome::kFailed);
  CHECK(ev.message.find("device_world_up") != std::string::npos);
  CHECK_FALSE(cal.has_calibration());

  cfg.device_world_up = rig.R_GM * Vec3::UnitY();
  Calibrator ok(cfg, 30);
  k = 0;
  REQUIRE(calibrate(ok, rig, CalibrationConfig::identity_pose(), k).outcome == Calibrator::Outcome::kCalibrated);
  double rot_deg, acc;
  check_recovers(ok.calibration(), rig, &rot_deg, &acc);
  CHECK(rot_deg < 1.0);
  CHECK(acc < 0.15);

  // Accelerations in g instead of m/s² are caught.
  std::array<StillMean, core::kNumImuLocations> means{};
  means[0].valid = true;
  means[0].acc_mps2 = Vec3(0, 1.0, 0);
  const auto res = Calibration::solve(means, CalibrationConfig{});
  CHECK_FALSE(res);
  CHECK(res.error.find("not gravity") != std::string::npos);
  CHECK_FALSE(Calibration::solve(std::array<StillMean, core::kNumImuLocations>{}, CalibrationConfig{}));
}

TEST_CASE("re-calibration on command replaces the calibration only when it succeeds", "[calibration]") {
  Rig rig = make_rig(51);
  CalibrationConfig cfg;
  cfg.timeout_s = 5.0;
  Calibrator cal(cfg, 30);
  int64_t k = 0;
  REQUIRE(calibrate(cal, rig, CalibrationConfig::identity_pose(), k).outcome == Calibrator::Outcome::kCalibrated);
  // The right wrist's strap slips by 30 degrees: its bone now reads wrong ...
  Rig slipped = rig;
  slipped.R_BS[2] = rig.R_BS[2] * core::rot_x(30 * kDeg);
  double rot_deg, acc;
  check_recovers(cal.calibration(), slipped, &rot_deg, &acc);
  CHECK(rot_deg > 25.0);
  // ... a request that never sees stillness times out and keeps the old calibration ...
  cal.request();
  CHECK(cal.pending());
  std::mt19937 rng(3);
  Calibrator::Event ev;
  for (int i = 0; i < 200 && ev.outcome == Calibrator::Outcome::kNone; ++i) {
    std::array<Mat3, core::kNumImuLocations> R;
    for (auto& m : R) m = random_rotation(rng);
    ev = cal.feed(slipped.frame(k++, R, zero_acc(), &rng));
  }
  CHECK(ev.outcome == Calibrator::Outcome::kFailed);
  CHECK(ev.message.find("no still window") != std::string::npos);
  CHECK(cal.has_calibration());
  // ... and a new T-pose fixes it.
  REQUIRE(calibrate(cal, slipped, CalibrationConfig::identity_pose(), k).outcome == Calibrator::Outcome::kCalibrated);
  check_recovers(cal.calibration(), slipped, &rot_deg, &acc);
  CHECK(rot_deg < 1.0);
}

TEST_CASE("a re-calibration leaves out, and names, a sensor absent during its still window", "[calibration]") {
  Rig rig = make_rig(52);
  Calibrator cal(CalibrationConfig{}, 30);
  int64_t k = 0;
  const auto first = calibrate(cal, rig, CalibrationConfig::identity_pose(), k);
  REQUIRE(first.outcome == Calibrator::Outcome::kCalibrated);
  CHECK(first.message.find("no longer calibrated") == std::string::npos);
  CHECK(cal.calibration().calibrated_mask() == core::kAllImus);
  Rig pocket_out = rig;
  pocket_out.worn = core::kAllImus & ~(1u << core::index_of(core::ImuLocation::RP));
  const auto again = calibrate(cal, pocket_out, CalibrationConfig::identity_pose(), k);
  REQUIRE(again.outcome == Calibrator::Outcome::kCalibrated);
  CHECK_FALSE(cal.calibration().calibrated(core::ImuLocation::RP));
  CHECK(cal.calibration().calibrated(core::ImuLocation::LP));
  CHECK(again.message.find("no longer calibrated (absent during the still window): RP") != std::string::npos);
}

TEST_CASE("applying a frame honours presence, calibration and the enabled set", "[calibration]") {
  Rig rig = make_rig(61);
  Calibrator cal(CalibrationConfig{}, 30);
  int64_t k = 0;
  REQUIRE(calibrate(cal, rig, CalibrationConfig::identity_pose(), k).outcome == Calibrator::Outcome::kCalibrated);
  auto fr = rig.frame(500, CalibrationConfig::identity_pose(), zero_acc());
  fr.sensors[3].present = false;
  fr.sensors[4].q_world_sensor.reset();  // no orientation: cannot give a bone rotation
  const auto out = cal.calibration().apply(fr, core::kAllImus & ~(1u << 1));
  CHECK(out.index == 500);
  CHECK(out.present_mask() == 0b00101u);
  CHECK(out.imus[1].R_world_bone == Mat3::Zero());  // disabled: absent, zeros
  CHECK(out.imus[3].acc_world_mps2 == Vec3::Zero());
  CHECK(core::rotation_angle_between(out.imus[0].R_world_bone, Mat3::Identity()) < 1 * kDeg);
  // An uncalibrated location is absent even when present in the frame.
  Calibration none;
  CHECK(none.apply(fr).present_mask() == 0);
  // A spare sensor put on at a calibrated location (another id) has its own mounting and bias: it is
  // absent until the next calibration, and calibrated_for says so.
  auto swapped = rig.frame(501, CalibrationConfig::identity_pose(), zero_acc());
  swapped.sensors[2].sensor_id = 999;
  CHECK(cal.calibration().apply(swapped).present_mask() == (core::kAllImus & ~(1u << 2)));
  CHECK(cal.calibration().calibrated(ImuLocation::RW));
  CHECK_FALSE(cal.calibration().calibrated_for(ImuLocation::RW, 999));
  CHECK(cal.calibration().calibrated_for(ImuLocation::RW, 102));
}
