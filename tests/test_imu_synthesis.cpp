// IMU synthesis: sensor sites, the acceleration stencil against analytic motion, specific force, orientations.
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>

#include "pipeline/core/skeleton.h"
#include "pipeline/imu/imu.h"
#include "tests/test_motion_support.h"

using namespace ego4o;
using core::Mat3;
using core::Vec3;

namespace {

using Pose = test::FkPose;
using PoseFn = std::function<Pose(double t_s)>;

// The sites written out again from the documented numbers (docs/DATA.md), independently of sites.cpp.
Vec3 site_from_fk(const core::FkResult& fk, int s) {
  const auto& p = fk.p_world_m;
  const auto& R = fk.R_world_bone;
  switch (s) {
    case 0:
      return p[15] + R[15] * Vec3(0.0, 0.06, 0.09);
    case 1:
      return p[18] + 0.88 * (p[20] - p[18]) + R[18] * Vec3(0.0, 0.03, 0.0);
    case 2:
      return p[19] + 0.88 * (p[21] - p[19]) + R[19] * Vec3(0.0, 0.03, 0.0);
    case 3:
      return p[1] + 0.30 * (p[4] - p[1]) + R[1] * Vec3(0.02, 0.0, 0.07);
    default:
      return p[2] + 0.30 * (p[5] - p[2]) + R[2] * Vec3(-0.02, 0.0, 0.07);
  }
}

Vec3 site_at(const PoseFn& pose, int s, double t_s) {
  const Pose p = pose(t_s);
  return site_from_fk(core::smpl_forward_kinematics(p.local, p.pelvis_m), s);
}

// Continuous-time second derivative of a site by a fine central difference of the analytic pose
// (h = 1e-4 s: truncation ~1e-8 relative, rounding ~1e-7 m/s^2), the "exact" reference.
Vec3 reference_acc(const PoseFn& pose, int s, double t_s) {
  const double h = 1e-4;
  return (site_at(pose, s, t_s - h) - 2.0 * site_at(pose, s, t_s) + site_at(pose, s, t_s + h)) / (h * h);
}

// A whole-body analytic motion: walking-like root translation and yaw, hips, elbows, neck.
Pose general_pose(double t) {
  Pose p;
  const double w = 2.0 * M_PI;
  p.pelvis_m = Vec3(0.15 * std::sin(w * 0.5 * t), 0.92 + 0.03 * std::sin(w * 1.8 * t), 0.8 * t);
  p.local[0] = core::rot_y(0.4 * std::sin(w * 0.3 * t)) * core::rot_x(0.1 * std::sin(w * 0.9 * t));
  p.local[core::kLHip] = core::rot_x(0.5 * std::sin(w * 0.9 * t));
  p.local[core::kRHip] = core::rot_x(-0.5 * std::sin(w * 0.9 * t)) * core::rot_z(0.1 * std::sin(w * 0.4 * t));
  p.local[core::kLShoulder] = core::rot_z(-1.0 + 0.3 * std::sin(w * 0.7 * t));
  p.local[core::kRShoulder] = core::rot_z(1.0 - 0.3 * std::sin(w * 0.6 * t));
  p.local[core::kLElbow] = core::rot_y(0.8 * std::sin(w * 1.1 * t));
  p.local[core::kRElbow] = core::rot_y(-0.6 * std::sin(w * 0.8 * t)) * core::rot_x(0.3 * std::sin(w * 0.5 * t));
  p.local[core::kNeck] = core::rot_x(0.3 * std::sin(w * 0.6 * t));
  return p;
}

}  // namespace

TEST_CASE("stencil spans about 1/15 s at every rate", "[imu][synthesis]") {
  CHECK(imu::stencil_frames(120.0) == 8);
  CHECK(imu::stencil_frames(60.0) == 4);
  CHECK(imu::stencil_frames(30.0) == 2);
  CHECK(imu::stencil_frames(100.0) == 7);
  CHECK(imu::stencil_frames(10.0) == 1);
  CHECK_THROWS(imu::stencil_frames(0.0));
}

TEST_CASE("sites sit where the documentation says, in T-pose", "[imu][synthesis]") {
  const auto m = test::motion_by_fk(3, 120.0, [](double) { return Pose{}; });
  const auto& P = m.joints;
  const Vec3 lw = imu::site_position(imu::sensor_site(core::ImuLocation::LW), m, 0);
  CHECK((lw - (P.at(0, 18) + 0.88 * (P.at(0, 20) - P.at(0, 18)) + Vec3(0, 0.03, 0))).norm() < 1e-12);
  CHECK((lw - P.at(0, 20)).norm() < 0.05);  // a watch is near the wrist
  const Vec3 rp = imu::site_position(imu::sensor_site(core::ImuLocation::RP), m, 0);
  CHECK(rp.z() - P.at(0, 2).z() == Approx(0.07 - 0.30 * (P.at(0, 2).z() - P.at(0, 5).z())).margin(1e-9));
  CHECK(rp.x() < P.at(0, 2).x());  // outwards on the right leg
  CHECK(rp.y() < P.at(0, 2).y() - 0.08);
  CHECK(rp.y() > P.at(0, 2).y() - 0.38 / 3);  // upper third of the thigh
  const Vec3 h = imu::site_position(imu::sensor_site(core::ImuLocation::H), m, 0);
  CHECK(h.z() - P.at(0, 15).z() == Approx(0.09));
  CHECK(h.y() > P.at(0, 15).y());
  // A watch on the back of the wrist stays there when the forearm turns.
  Pose bent;
  bent.local[core::kLElbow] = core::rot_x(M_PI / 2);  // pronate the left forearm 90 degrees
  const auto mb = test::motion_by_fk(3, 120.0, [&](double) { return bent; });
  const Vec3 lwb = imu::site_position(imu::sensor_site(core::ImuLocation::LW), mb, 0);
  CHECK((lwb - (mb.joints.at(0, 18) + 0.88 * (mb.joints.at(0, 20) - mb.joints.at(0, 18)) + Vec3(0, 0, 0.03))).norm() <
        1e-12);
}

TEST_CASE("stencil acceleration of a translating body is exact up to the stencil's sinc factor", "[imu][synthesis]") {
  const Vec3 A(0.2, 0.05, -0.1);
  const double w = 2.0 * M_PI * 0.8;
  auto pose = [&](double t) {
    Pose p;
    p.pelvis_m = Vec3(0.0, 0.92, 0.0) + A * std::sin(w * t);
    return p;
  };
  for (double fps : {120.0, 60.0, 30.0, 100.0}) {
    const int frames = static_cast<int>(4 * fps);
    const auto tracks = imu::synthesize(test::motion_by_fk(frames, fps, pose));
    const int n = imu::stencil_frames(fps);
    auto factor = [&](int m) {  // (p(t-h) - 2p(t) + p(t+h)) / h^2 = -A w^2 sin(wt) * factor for a sinusoid
      const double x = w * m / fps;
      return (2.0 - 2.0 * std::cos(x)) / (x * x);
    };
    double max_err = 0.0;
    for (int s = 0; s < core::kNumImuLocations; ++s) {
      for (int t = 1; t < frames - 1; ++t) {
        const int m = std::min({n, t, frames - 1 - t});
        const Vec3 exact = -A * w * w * std::sin(w * t / fps);
        max_err = std::max(max_err, (tracks.sensor[s].acc_world_mps2[t] - factor(m) * exact).norm());
      }
      // End frames repeat their neighbours (one-sided second difference).
      CHECK(tracks.sensor[s].acc_world_mps2[0] == tracks.sensor[s].acc_world_mps2[1]);
      CHECK(tracks.sensor[s].acc_world_mps2[frames - 1] == tracks.sensor[s].acc_world_mps2[frames - 2]);
    }
    INFO("fps " << fps << " n " << n << " sinc factor " << factor(n));
    CHECK(max_err < 1e-8);
    // The truncation of the full stencil is the expected (w h)^2 / 12 ~ 1.2% at 0.8 Hz: not nothing.
    CHECK(1.0 - factor(n) == Approx(std::pow(w * n / fps, 2) / 12.0).epsilon(0.01));
  }
}

TEST_CASE("stencil acceleration of a rotating forearm matches the analytic derivative", "[imu][synthesis]") {
  const Vec3 u = Vec3(0.3, 1.0, 0.2).normalized();
  const double th0 = 0.8, w = 2.0 * M_PI * 1.5;
  auto pose = [&](double t) {
    Pose p;
    p.local[core::kLElbow] = core::axis_angle_to_matrix(u * (th0 * std::sin(w * t)));
    return p;
  };
  const double fps = 120.0;
  const int frames = 360;
  const auto motion = test::motion_by_fk(frames, fps, pose);
  // p = p_elbow + R(theta) r  =>  a = R(theta) (K^2 theta'^2 + K theta'') r,  K = [u]x.
  Mat3 K;
  K << 0, -u.z(), u.y(), u.z(), 0, -u.x(), -u.y(), u.x(), 0;
  const Vec3 r = 0.88 * core::kSmplRestOffsets[core::kLWrist] + Vec3(0.0, 0.03, 0.0);
  auto analytic = [&](double t) {
    const double th = th0 * std::sin(w * t), thd = th0 * w * std::cos(w * t), thdd = -th0 * w * w * std::sin(w * t);
    return Vec3(core::axis_angle_to_matrix(u * th) * (K * K * r * thd * thd + K * r * thdd));
  };
  // Error of the stencil = its leading truncation term h^2/12 a''(t) plus O(h^4): check both the
  // size and that the error is that term (a'' of the analytic a by a fine central difference).
  auto errors = [&](int n) {
    imu::SynthesisOptions opt;
    opt.stencil_frames = n;
    const auto tr = imu::synthesize(motion, opt);
    const double h = n / fps, d = 1e-3;
    double err = 0.0, resid = 0.0, peak = 0.0;
    for (int t = 8; t < frames - 8; ++t) {
      const double ts = t / fps;
      const Vec3 a = analytic(ts);
      const Vec3 e = tr[core::ImuLocation::LW].acc_world_mps2[t] - a;
      const Vec3 leading = (analytic(ts - d) - 2.0 * a + analytic(ts + d)) / (d * d) * (h * h / 12.0);
      err = std::max(err, e.norm());
      resid = std::max(resid, (e - leading).norm());
      peak = std::max(peak, a.norm());
      // The analytic formula agrees with the continuous reference.
      if (t % 50 == 0) REQUIRE((reference_acc(pose, 1, ts) - a).norm() < 1e-5);
    }
    return std::array<double, 3>{err, resid, peak};
  };
  const auto e8 = errors(8);  // the default at 120 Hz
  const auto e2 = errors(2);
  INFO("peak |a| " << e8[2] << " m/s^2; max error n=8: " << e8[0] << " (beyond h^2/12 a'': " << e8[1]
                   << "), n=2: " << e2[0] << " (" << e2[1] << ")");
  CHECK(e8[2] > 10.0);
  CHECK(e8[0] < 0.15 * e8[2]);  // 1.5 Hz, 0.8 rad: harmonics up to ~4.5 Hz against a 1/15 s step
  CHECK(e8[1] < 0.2 * e8[0]);   // the error is the stencil's truncation, nothing else
  CHECK(e2[1] < 0.02 * e2[0]);
  // Second-order truncation: a 4x shorter step is ~16x more accurate.
  CHECK(e8[0] / e2[0] > 12.0);
  CHECK(e8[0] / e2[0] < 20.0);
  // Other sensors do not move.
  const auto tr = imu::synthesize(motion);
  for (auto l : {core::ImuLocation::H, core::ImuLocation::RW, core::ImuLocation::LP, core::ImuLocation::RP}) {
    for (int t = 0; t < frames; ++t) REQUIRE(tr[l].acc_world_mps2[t].norm() < 1e-9);
  }
}

TEST_CASE("whole-body motion: stencil of the site positions, close to the continuous derivative", "[imu][synthesis]") {
  const double fps = 120.0;
  const int frames = 600;
  const auto motion = test::motion_by_fk(frames, fps, general_pose);
  const auto tracks = imu::synthesize(motion);
  REQUIRE(tracks.frames == frames);
  REQUIRE(tracks.fps == fps);
  imu::check_tracks(tracks);
  for (int s = 0; s < core::kNumImuLocations; ++s) {
    // Site positions recomputed from the output joints and rotations; an 8-frame stencil by hand.
    std::vector<Vec3> p(frames);
    for (int t = 0; t < frames; ++t) {
      core::FkResult fk;
      for (int j = 0; j < core::kBodyJoints; ++j) {
        fk.p_world_m.push_back(motion.joints.at(t, j));
        fk.R_world_bone.push_back(motion.rot(t, j));
      }
      p[t] = site_from_fk(fk, s);
    }
    double err_fd = 0.0, sq_err = 0.0, sq_ref = 0.0;
    for (int t = 8; t < frames - 8; ++t) {
      const Vec3 fd = (p[t - 8] - 2.0 * p[t] + p[t + 8]) * (fps * fps / 64.0);
      err_fd = std::max(err_fd, (tracks.sensor[s].acc_world_mps2[t] - fd).norm());
      const Vec3 ref = reference_acc(general_pose, s, t / fps);
      sq_err += (tracks.sensor[s].acc_world_mps2[t] - ref).squaredNorm();
      sq_ref += ref.squaredNorm();
    }
    // Near the ends the stencil shrinks: frame 3 uses a 3-frame step.
    const Vec3 fd3 = (p[0] - 2.0 * p[3] + p[6]) * (fps * fps / 9.0);
    CHECK((tracks.sensor[s].acc_world_mps2[3] - fd3).norm() < 1e-8);
    const double rel = std::sqrt(sq_err / sq_ref);
    INFO("sensor " << core::kImuLocationCodes[s] << ": rms |a| " << std::sqrt(sq_ref / (frames - 16))
                   << " m/s^2, relative rms error vs continuous " << rel);
    CHECK(err_fd < 1e-8);
    CHECK(rel < 0.08);  // measured 3-5% for this motion with the 1/15 s step
    CHECK(rel > 1e-4);  // the stencil does smooth: the test would notice a different step
  }
}

TEST_CASE("sensor orientation is the bone's: the forearm and thigh directions follow the joints", "[imu][synthesis]") {
  const auto motion = test::motion_by_fk(240, 120.0, general_pose);
  const auto tracks = imu::synthesize(motion);
  struct Bone {
    core::ImuLocation loc;
    int from, to;
  };
  for (const Bone b : {Bone{core::ImuLocation::LW, 18, 20}, Bone{core::ImuLocation::RW, 19, 21},
                       Bone{core::ImuLocation::LP, 1, 4}, Bone{core::ImuLocation::RP, 2, 5}}) {
    const Vec3 rest_dir = core::kSmplRestOffsets[b.to].normalized();
    double worst = 0.0;
    for (int t = 0; t < motion.frames(); ++t) {
      const Vec3 d = (motion.joints.at(t, b.to) - motion.joints.at(t, b.from)).normalized();
      const Vec3 sensed = tracks[b.loc].R_world_sensor[t] * rest_dir;
      worst = std::max(worst, (sensed - d).norm());
    }
    CHECK(worst < 1e-12);
  }
  for (int t = 0; t < motion.frames(); ++t) {
    REQUIRE(tracks[core::ImuLocation::H].R_world_sensor[t] == motion.rot(t, core::kHead));
  }
  // The forearm really moves, so the check above could fail.
  const Vec3 d0 = motion.joints.at(0, 20) - motion.joints.at(0, 18);
  const Vec3 d1 = motion.joints.at(30, 20) - motion.joints.at(30, 18);
  CHECK(std::acos(d0.normalized().dot(d1.normalized())) > 0.2);
}

TEST_CASE("specific force: +9.81 along the up axis at rest, and the round trip to free acceleration",
          "[imu][synthesis]") {
  Pose hanging;
  hanging.local[core::kLShoulder] = core::rot_z(-M_PI / 2);  // left arm down
  hanging.local[core::kRElbow] = core::rot_y(0.7);
  hanging.local[0] = core::rot_y(0.9);
  for (const Pose& pose : {Pose{}, hanging}) {
    const auto tracks = imu::synthesize(test::motion_by_fk(30, 60.0, [&](double) { return pose; }));
    for (const auto& tr : tracks.sensor) {
      for (int k = 0; k < tracks.frames; ++k) {
        REQUIRE(tr.acc_world_mps2[k].norm() < 1e-9);
        const Vec3 f = imu::free_to_specific_force(tr.acc_world_mps2[k], tr.R_world_sensor[k]);
        REQUIRE(f.norm() == Approx(9.81));
        // The axis the sensor has pointing up reads +9.81.
        const Vec3 up_in_sensor = tr.R_world_sensor[k].transpose() * Vec3::UnitY();
        REQUIRE(f.dot(up_in_sensor) == Approx(9.81));
        REQUIRE((imu::specific_force_to_free(f, tr.R_world_sensor[k])).norm() < 1e-9);
      }
    }
  }
  // T-pose: the bone frame is the world frame, so the reading is exactly (0, +9.81, 0).
  CHECK((imu::free_to_specific_force(Vec3::Zero(), Mat3::Identity()) - Vec3(0, 9.81, 0)).norm() < 1e-15);
  // Accelerating upwards at 2 m/s^2 reads more, free fall reads nothing.
  CHECK(imu::free_to_specific_force(Vec3(0, 2, 0), Mat3::Identity()).y() == Approx(11.81));
  CHECK(imu::free_to_specific_force(Vec3(0, -9.81, 0), core::rot_x(0.3)).norm() < 1e-12);
  // Round trip of arbitrary values.
  const Mat3 R = core::axis_angle_to_matrix(Vec3(0.3, -1.2, 0.5));
  const Vec3 a(1.5, -0.3, 4.0);
  CHECK((imu::specific_force_to_free(imu::free_to_specific_force(a, R), R) - a).norm() < 1e-12);
}

TEST_CASE("synthesis rejects motions it cannot use", "[imu][synthesis]") {
  core::SmplMotion m = test::motion_by_fk(10, 120.0, [](double) { return Pose{}; });
  m.fps = 0.0;
  CHECK_THROWS_AS(imu::synthesize(m), std::invalid_argument);
  m.fps = 120.0;
  m.R_world_bone.pop_back();
  CHECK_THROWS_AS(imu::synthesize(m), std::invalid_argument);
  core::SmplMotion small;
  small.fps = 30.0;
  small.joints = core::JointSeq(5, 21);
  small.R_world_bone.assign(5 * 21, Mat3::Identity());
  CHECK_THROWS_AS(imu::synthesize(small), std::invalid_argument);
  // Two frames: no second difference, zeros rather than garbage.
  const auto two = imu::synthesize(test::motion_by_fk(2, 120.0, [](double) { return Pose{}; }));
  CHECK(two.sensor[1].acc_world_mps2[1].norm() == 0.0);
}
