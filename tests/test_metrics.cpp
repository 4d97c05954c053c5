// Metrics against hand-computed cases.
#include <catch2/catch.hpp>
#include <random>

#include "pipeline/core/metrics.h"
#include "pipeline/core/skeleton.h"

using namespace ego4o::core;

namespace {

JointSeq rest_sequence(int frames) {
  const auto rest = smpl_rest_positions();
  JointSeq s(frames, kBodyJoints);
  for (int t = 0; t < frames; ++t)
    for (int j = 0; j < kBodyJoints; ++j) s.at(t, j) = rest[j];
  return s;
}

}  // namespace

TEST_CASE("MPJPE of a known offset", "[metrics]") {
  JointSeq gt = rest_sequence(10), pred = gt;
  // Moving one non-root joint by 3 cm: root-relative error = 0.03 / 22 per frame.
  for (int t = 0; t < 10; ++t) pred.at(t, kLWrist) += Vec3(0.03, 0, 0);
  CHECK(mpjpe_m(pred, gt) == Approx(0.03 / 22));
  PoseMetrics m;
  m.add(pred, gt, 30.0);
  CHECK(m.mpjpe_mm() == Approx(30.0 / 22));
  CHECK(m.frames() == 10);
}

TEST_CASE("root-relative MPJPE ignores a translation, the global error does not", "[metrics]") {
  JointSeq gt = rest_sequence(5), pred = gt;
  for (auto& p : pred.p_m) p += Vec3(0.5, 0.1, -0.2);
  PoseMetrics m;
  m.add(pred, gt, 30.0);
  CHECK(m.mpjpe_mm() == Approx(0.0).margin(1e-9));
  CHECK(m.pa_mpjpe_mm() == Approx(0.0).margin(1e-6));
  CHECK(m.global_mpjpe_mm() == Approx(1000.0 * Vec3(0.5, 0.1, -0.2).norm()));
}

TEST_CASE("PA-MPJPE recovers a similarity transform", "[metrics]") {
  JointSeq gt = rest_sequence(3), pred = gt;
  const Mat3 R = rot_y(0.8) * rot_x(-0.3);
  for (auto& p : pred.p_m) p = 1.3 * (R * p) + Vec3(1, 2, 3);
  CHECK(pa_mpjpe_m(pred, gt) == Approx(0.0).margin(1e-9));
  CHECK(mpjpe_m(pred, gt) > 0.05);  // a rotation is not removed by root centring
  // Alignment recovers the exact transform's inverse.
  std::vector<Vec3> src(pred.p_m.begin(), pred.p_m.begin() + kBodyJoints);
  std::vector<Vec3> dst(gt.p_m.begin(), gt.p_m.begin() + kBodyJoints);
  const auto aligned = procrustes_align(src, dst);
  for (int j = 0; j < kBodyJoints; ++j) CHECK((aligned[j] - dst[j]).norm() < 1e-9);
}

TEST_CASE("PA-MPJPE of noise is below MPJPE", "[metrics]") {
  JointSeq gt = rest_sequence(20), pred = gt;
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 0.02);
  for (auto& p : pred.p_m) p += Vec3(n(rng), n(rng), n(rng));
  const double pa = pa_mpjpe_m(pred, gt), mp = mpjpe_m(pred, gt);
  CHECK(pa > 0.0);
  CHECK(pa < mp);
}

TEST_CASE("jitter: zero for constant velocity, exact for a cubic", "[metrics]") {
  const double fps = 30.0;
  JointSeq s(40, 2);
  for (int t = 0; t < 40; ++t) {
    s.at(t, 0) = Vec3(0.1 * t, 0, 0.02 * t);  // constant velocity
    const double ts = t / fps;
    s.at(t, 1) = Vec3(0, 2.0 * ts * ts * ts, 0);  // x = 2 t^3: jerk = 12 m/s^3 everywhere
  }
  JointSeq lin(40, 1), cub(40, 1);
  for (int t = 0; t < 40; ++t) {
    lin.at(t, 0) = s.at(t, 0);
    cub.at(t, 0) = s.at(t, 1);
  }
  CHECK(jitter_m_s3(lin, fps) == Approx(0.0).margin(1e-6));
  CHECK(jitter_m_s3(cub, fps) == Approx(12.0).epsilon(1e-9));
  PoseMetrics m;
  m.add(cub, cub, fps);
  CHECK(m.jitter_km_s3() == Approx(0.012).epsilon(1e-9));
  CHECK(m.gt_jitter_km_s3() == Approx(0.012).epsilon(1e-9));
  // The frame rate matters: the same samples read at 60 fps have 8x the jerk.
  CHECK(jitter_m_s3(cub, 60.0) == Approx(96.0).epsilon(1e-9));
}

TEST_CASE("metrics pool frames across windows", "[metrics]") {
  JointSeq gt1 = rest_sequence(10), p1 = gt1;
  JointSeq gt2 = rest_sequence(30), p2 = gt2;
  for (int t = 0; t < 10; ++t) p1.at(t, kHead) += Vec3(0, 0.022, 0);
  PoseMetrics a, b;
  a.add(p1, gt1, 30);
  b.add(p2, gt2, 30);
  a.merge(b);
  CHECK(a.frames() == 40);
  CHECK(a.mpjpe_mm() == Approx(1.0 * 10 / 40));  // 22 mm / 22 joints = 1 mm on 10 of 40 frames
  JointSeq bad(3, kBodyJoints);
  CHECK_THROWS(a.add(bad, gt1, 30));
}
