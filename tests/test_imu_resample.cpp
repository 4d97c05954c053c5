// Resampling IMU tracks: smooth signals survive 120 -> 30 Hz, jittered stamps, dropped samples and gaps.
#include <catch2/catch.hpp>

#include <cmath>

#include "pipeline/core/clock.h"
#include "pipeline/core/skeleton.h"
#include "pipeline/imu/imu.h"
#include "tests/test_motion_support.h"

using namespace ego4o;
using core::Mat3;
using core::Vec3;

namespace {

constexpr double kTwoPi = 2.0 * M_PI;

Vec3 acc_at(double t, int s) {
  return Vec3(std::sin(kTwoPi * 0.7 * t + s), 2.0 * std::cos(kTwoPi * 1.3 * t), 0.5 * std::sin(kTwoPi * 0.2 * t) + s);
}
Mat3 rot_at(double t, int s) {
  return core::rot_y(1.0 * std::sin(kTwoPi * 0.5 * t) + s) * core::rot_x(0.3 * t) *
         core::rot_z(0.2 * std::cos(kTwoPi * 0.9 * t));
}

// Samples of the analytic signal at each sample's own timestamp.
imu::ImuTracks sample_tracks(double fps, int frames, double jitter_frac = 0.0) {
  auto tr = imu::ImuTracks::allocate(fps, frames);
  for (int s = 0; s < core::kNumImuLocations; ++s) {
    for (int k = 0; k < frames; ++k) {
      // Deterministic irregular stamps: a fraction of a period either way.
      const double dt = jitter_frac / fps * std::sin(12.9898 * k + 78.233 * s);
      const double t = k / fps + dt;
      tr.sensor[s].t_ns[k] = core::s_to_ns(t);
      tr.sensor[s].acc_world_mps2[k] = acc_at(t, s);
      tr.sensor[s].R_world_sensor[k] = rot_at(t, s);
    }
  }
  return tr;
}

struct Err {
  double acc = 0.0, rot_rad = 0.0;
  int valid = 0;
};
// skip_ends: leave out the first and last output samples, which may hold a jittered end sample.
Err compare_to_analytic(const imu::ImuTracks& out, bool skip_ends = false) {
  Err e;
  for (int s = 0; s < core::kNumImuLocations; ++s) {
    for (int k = 0; k < out.frames; ++k) {
      if (skip_ends && (k == 0 || k == out.frames - 1)) continue;
      if (!out.sensor[s].valid[k]) continue;
      ++e.valid;
      const double t = core::ns_to_s(out.sensor[s].t_ns[k]);
      e.acc = std::max(e.acc, (out.sensor[s].acc_world_mps2[k] - acc_at(t, s)).norm());
      e.rot_rad = std::max(e.rot_rad, core::rotation_angle_between(out.sensor[s].R_world_sensor[k], rot_at(t, s)));
    }
  }
  return e;
}

}  // namespace

TEST_CASE("120 -> 30 Hz keeps a smooth signal: exact on the shared instants", "[imu][resample]") {
  const auto in = sample_tracks(120.0, 1201);  // 10 s
  const auto out = imu::resample(in, 30.0);
  imu::check_tracks(out);
  REQUIRE(out.fps == 30.0);
  REQUIRE(out.frames == 301);
  for (int s = 0; s < core::kNumImuLocations; ++s) {
    for (int k = 0; k < out.frames; ++k) {
      REQUIRE(out.sensor[s].valid[k] == 1);
      REQUIRE(out.sensor[s].t_ns[k] == imu::nominal_t_ns(k, 30.0));
      REQUIRE((out.sensor[s].acc_world_mps2[k] - in.sensor[s].acc_world_mps2[4 * k]).norm() < 1e-12);
      REQUIRE(core::rotation_angle_between(out.sensor[s].R_world_sensor[k], in.sensor[s].R_world_sensor[4 * k]) < 1e-7);
    }
  }
}

TEST_CASE("a non-integer ratio interpolates within the linear/slerp error bound", "[imu][resample]") {
  const auto in = sample_tracks(120.0, 1201);
  const auto out = imu::resample(in, 45.0);
  REQUIRE(out.frames == 451);
  const Err e = compare_to_analytic(out);
  // Linear interpolation error <= h^2/8 max|a''| = (1/120)^2 / 8 * (2 (2 pi 1.3)^2) ~ 1.2e-3.
  INFO("max acc error " << e.acc << " m/s^2, max rotation error " << e.rot_rad << " rad");
  CHECK(e.valid == 5 * 451);
  CHECK(e.acc < 1.3e-3);
  CHECK(e.acc > 1e-5);  // it does interpolate
  CHECK(e.rot_rad < 1e-3);
  // Upsampling works too.
  const Err up = compare_to_analytic(imu::resample(in, 200.0));
  CHECK(up.acc < 1.3e-3);
  CHECK(up.rot_rad < 1e-3);
}

TEST_CASE("resampling uses each sample's own (jittered) timestamp", "[imu][resample]") {
  const auto in = sample_tracks(100.0, 1001, 0.3);
  const Err e = compare_to_analytic(imu::resample(in, 30.0), true);
  INFO("max acc error " << e.acc << ", rot " << e.rot_rad);
  CHECK(e.valid == 5 * 299);
  CHECK(e.acc < 4e-3);
  CHECK(e.rot_rad < 3e-3);
  // Ignoring the stamps (treating the samples as on the nominal grid) would be far worse.
  auto nominal = in;
  for (auto& s : nominal.sensor) {
    for (int k = 0; k < nominal.frames; ++k) s.t_ns[k] = imu::nominal_t_ns(k, 100.0);
  }
  CHECK(compare_to_analytic(imu::resample(nominal, 30.0), true).acc > 3.0 * e.acc);
}

TEST_CASE("short dropouts are bridged, long gaps become dropped output", "[imu][resample]") {
  auto in = sample_tracks(120.0, 1201);
  for (int k = 100; k < 105; ++k) imu::drop_sample(in.sensor[1], k);  // 42 ms: bridged
  for (int k = 600; k < 640; ++k) imu::drop_sample(in.sensor[2], k);  // 333 ms: not bridged
  for (int k = 0; k < 30; ++k) imu::drop_sample(in.sensor[3], k);     // the first 250 ms
  imu::zero_absent(in, core::kAllImus & ~(1u << 4));                  // RP absent
  const auto out = imu::resample(in, 30.0);
  imu::check_tracks(out);
  // Bridged: valid, and close to the signal (linear over 6 periods: h^2/8 |a''| ~ 0.04).
  double err = 0.0;
  for (int k = 24; k <= 27; ++k) {
    REQUIRE(out.sensor[1].valid[k]);
    err = std::max(err, (out.sensor[1].acc_world_mps2[k] - acc_at(k / 30.0, 1)).norm());
  }
  CHECK(err < 0.05);
  // The long gap: samples 599 and 640 are 41 periods apart; outputs strictly between are dropped.
  int dropped = 0;
  for (int k = 0; k < out.frames; ++k) {
    const double t = k / 30.0;
    const bool in_gap = t > 599 / 120.0 && t < 640 / 120.0;
    REQUIRE(out.sensor[2].valid[k] == (in_gap ? 0 : 1));
    if (in_gap) {
      ++dropped;
      REQUIRE(out.sensor[2].acc_world_mps2[k] == Vec3::Zero());
      REQUIRE(out.sensor[2].R_world_sensor[k] == Mat3::Zero());
    }
  }
  CHECK(dropped == 10);
  // The clip start without samples: output held only within max_gap / 2 of the first valid one.
  for (int k = 0; k < 10; ++k) {
    const double t = k / 30.0;
    REQUIRE(out.sensor[3].valid[k] == (30 / 120.0 - t <= 0.05 + 1e-9 ? 1 : 0));
  }
  // An absent sensor stays absent: zero acceleration and the all-zero matrix (conventions.md).
  for (int k = 0; k < out.frames; ++k) {
    REQUIRE(out.sensor[4].valid[k] == 0);
    REQUIRE(out.sensor[4].R_world_sensor[k] == Mat3::Zero());
  }
  // A larger max_gap bridges the long gap.
  imu::ResampleOptions wide;
  wide.max_gap_s = 0.5;
  const auto out_wide = imu::resample(in, 30.0, wide);
  for (int k = 0; k < out_wide.frames; ++k) REQUIRE(out_wide.sensor[2].valid[k] == 1);
}

TEST_CASE("synthesised tracks survive 120 -> 30 Hz", "[imu][resample]") {
  // A smooth motion at 120 Hz and the same motion synthesised directly at 30 Hz: after resampling
  // the orientations agree exactly and the accelerations within the stencils' difference.
  auto pose_at = [](double t) {
    test::FkPose p;
    p.local[core::kLElbow] = core::rot_y(0.7 * std::sin(kTwoPi * 0.6 * t));
    p.local[core::kLShoulder] = core::rot_z(-0.8 + 0.2 * std::sin(kTwoPi * 0.4 * t));
    p.local[0] = core::rot_y(0.3 * t);
    p.pelvis_m = Vec3(0.2 * std::sin(kTwoPi * 0.5 * t), 0.92, 0.5 * t);
    return p;
  };
  const auto hi = imu::resample(imu::synthesize(test::motion_by_fk(1201, 120.0, pose_at)), 30.0);
  const auto lo = imu::synthesize(test::motion_by_fk(301, 30.0, pose_at));
  REQUIRE(hi.frames == lo.frames);
  double acc_err = 0.0, acc_peak = 0.0, rot_err = 0.0;
  for (int s = 0; s < core::kNumImuLocations; ++s) {
    for (int k = 2; k < lo.frames - 2; ++k) {  // both use the full 1/15 s stencil here
      acc_err = std::max(acc_err, (hi.sensor[s].acc_world_mps2[k] - lo.sensor[s].acc_world_mps2[k]).norm());
      acc_peak = std::max(acc_peak, lo.sensor[s].acc_world_mps2[k].norm());
      rot_err = std::max(rot_err,
                         core::rotation_angle_between(hi.sensor[s].R_world_sensor[k], lo.sensor[s].R_world_sensor[k]));
    }
  }
  INFO("peak " << acc_peak << " m/s^2, max difference " << acc_err);
  CHECK(acc_peak > 1.0);
  CHECK(acc_err < 1e-9);  // same instants, same 1/15 s step: identical up to rounding
  CHECK(rot_err < 1e-7);
}

TEST_CASE("resample rejects bad input", "[imu][resample]") {
  auto in = sample_tracks(60.0, 10);
  CHECK_THROWS_AS(imu::resample(in, 0.0), std::invalid_argument);
  in.sensor[0].t_ns[5] = in.sensor[0].t_ns[4];
  CHECK_THROWS_AS(imu::resample(in, 30.0), std::invalid_argument);
  CHECK(imu::resample(imu::ImuTracks::allocate(60.0, 0), 30.0).frames == 0);
}
