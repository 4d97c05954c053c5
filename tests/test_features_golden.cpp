// HumanML3D features against the reference files in ../shared/data/humanml3d-sample (humanml3d.md §10,
// golden/README.md): recovery, recomputation, the four golden clips, spot values, round trip, Std.npy pooling.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <string>

#include "pipeline/core/metrics.h"
#include "pipeline/core/npy.h"
#include "pipeline/core/skeleton.h"
#include "pipeline/features/humanml3d.h"
#include "pipeline/features/stats.h"
#include "tests/test_support.h"

using namespace ego4o;
using features::FeatureSeq;

namespace {

std::string sample_dir(const std::string& data) { return data + "/humanml3d-sample/"; }

core::JointSeq load_joints(const std::string& path) {
  const auto a = core::read_npy(path);
  REQUIRE(a.shape.size() == 3);
  REQUIRE(a.shape[1] == 22);
  REQUIRE(a.shape[2] == 3);
  core::JointSeq s(static_cast<int>(a.shape[0]), 22);
  for (size_t i = 0; i < s.p_m.size(); ++i) s.p_m[i] = core::Vec3(a.data[3 * i], a.data[3 * i + 1], a.data[3 * i + 2]);
  return s;
}

FeatureSeq load_features(const std::string& path) {
  const auto a = core::read_npy(path);
  REQUIRE(a.shape.size() == 2);
  REQUIRE(a.shape[1] == 263);
  FeatureSeq f(static_cast<int>(a.shape[0]));
  for (size_t i = 0; i < f.data.size(); ++i) f.data[i] = static_cast<float>(a.data[i]);
  return f;
}

// Max |a - b| per feature group of humanml3d.md §5 over rows [r0, r1); contacts as a count of flips.
struct GroupDiff {
  double root_rot = 0, root_lin = 0, root_y = 0, ric = 0, rot = 0, vel = 0;
  int contact_flips = 0;
};

GroupDiff diff(const FeatureSeq& a, const FeatureSeq& b, int r0, int r1) {
  GroupDiff g;
  for (int t = r0; t < r1; ++t)
    for (int d = 0; d < features::kFeatureDim; ++d) {
      const double e = std::abs(double(a.at(t, d)) - b.at(t, d));
      if (d < 1)
        g.root_rot = std::max(g.root_rot, e);
      else if (d < 3)
        g.root_lin = std::max(g.root_lin, e);
      else if (d < 4)
        g.root_y = std::max(g.root_y, e);
      else if (d < 67)
        g.ric = std::max(g.ric, e);
      else if (d < 193)
        g.rot = std::max(g.rot, e);
      else if (d < 259)
        g.vel = std::max(g.vel, e);
      else
        g.contact_flips += a.at(t, d) != b.at(t, d);
    }
  return g;
}

void print(const std::string& what, const GroupDiff& g) {
  std::printf("%-46s root_rot %.1e root_lin %.1e root_y %.1e ric %.1e rot %.1e vel %.1e contact flips %d\n",
              what.c_str(), g.root_rot, g.root_lin, g.root_y, g.ric, g.rot, g.vel, g.contact_flips);
}

double max_joint_diff(const core::JointSeq& a, const core::JointSeq& b, int frames) {
  double m = 0;
  for (int t = 0; t < frames; ++t)
    for (int j = 0; j < 22; ++j) m = std::max(m, (a.at(t, j) - b.at(t, j)).cwiseAbs().maxCoeff());
  return m;
}

}  // namespace

TEST_CASE("embedded target skeleton equals tmr/skeleton_example_h3d.npy rows 0..21", "[features][golden]") {
  auto data = ego4o::test::shared_data_or_skip();
  if (!data) return;
  const auto a = core::read_npy(sample_dir(*data) + "tmr/skeleton_example_h3d.npy");
  REQUIRE(a.shape == std::vector<int64_t>{52, 3});
  for (int j = 0; j < 22; ++j)
    for (int k = 0; k < 3; ++k) CHECK(features::target_skeleton_joints_m()[j][k] == a.data[3 * j + k]);  // exact
  // Its bone lengths are those of new_joints/012314.npy, which is on the target skeleton (README: 4.1e-7 m).
  const auto nj = load_joints(sample_dir(*data) + "HumanML3D/new_joints/012314.npy");
  double worst = 0;
  for (int j = 1; j < 22; ++j)
    worst = std::max(worst, std::abs((nj.at(0, j) - nj.at(0, core::kSmplParents[j])).norm() -
                                     features::target_offsets_m()[j].norm()));
  std::printf("target bone lengths vs new_joints/012314 frame 0: max %.1e m\n", worst);
  CHECK(worst < 1e-6);
}

TEST_CASE("recover_from_ric/rot(new_joint_vecs/012314) reproduce new_joints/012314", "[features][golden]") {
  auto data = ego4o::test::shared_data_or_skip();
  if (!data) return;
  const auto vecs = load_features(sample_dir(*data) + "HumanML3D/new_joint_vecs/012314.npy");
  const auto joints = load_joints(sample_dir(*data) + "HumanML3D/new_joints/012314.npy");
  REQUIRE(vecs.rows == 170);
  REQUIRE(joints.frames == 170);
  const double d_ric = max_joint_diff(features::recover_from_ric(vecs), joints, 170);
  const double d_rot = max_joint_diff(features::recover_from_rot(vecs), joints, 170);
  std::printf("recover_from_ric(new_joint_vecs) vs new_joints: max %.1e m; recover_from_rot: %.1e m\n", d_ric, d_rot);
  CHECK(d_ric <= 1e-5);
  CHECK(d_rot <= 1e-5);
}

TEST_CASE("features recomputed from new_joints/012314 match new_joint_vecs on rows 0-99", "[features][golden]") {
  auto data = ego4o::test::shared_data_or_skip();
  if (!data) return;
  const auto vecs = load_features(sample_dir(*data) + "HumanML3D/new_joint_vecs/012314.npy");
  const auto joints = load_joints(sample_dir(*data) + "HumanML3D/new_joints/012314.npy");
  const auto f = features::extract_features(joints);  // full process_file: steps 1-4 are near-identities here
  REQUIRE(f.rows == 169);
  // The stored vecs came from 171 raw frames; ours sees 170, so the sigma-20 facing differs near the end (§10).
  const auto g = diff(f, vecs, 0, 100);
  print("recomputed vs new_joint_vecs rows 0-99", g);
  for (double e : {g.root_rot, g.root_lin, g.root_y, g.ric, g.rot, g.vel}) CHECK(e <= 1e-5);
  CHECK(g.contact_flips == 0);
  print("recomputed vs new_joint_vecs rows 100-168 (info)", diff(f, vecs, 100, 169));

  // Spot values of humanml3d.md §10 (row 0).
  const double root[4] = {0.106373, -0.002094, 0.001620, 0.836999};
  for (int k = 0; k < 4; ++k) CHECK(f.at(0, k) == Approx(root[k]).margin(1e-6));
  const double ric1[3] = {0.080579, 0.773063, 0.006591};
  for (int k = 0; k < 3; ++k) CHECK(f.at(0, features::ric_index(1) + k) == Approx(ric1[k]).margin(1e-6));
  const double rot1[6] = {0.781761, -0.620291, 0.063942, 0.620291, 0.784056, 0.022260};
  for (int k = 0; k < 6; ++k) CHECK(f.at(0, features::rot_index(1) + k) == Approx(rot1[k]).margin(1e-6));
  const double vel0[3] = {-0.002389, -0.000667, 0.001142};
  for (int k = 0; k < 3; ++k) CHECK(f.at(0, features::vel_index(0) + k) == Approx(vel0[k]).margin(1e-6));
  for (int k = 0; k < 4; ++k) CHECK(f.at(0, 259 + k) == 1.f);
  CHECK(f.at(1, 0) == Approx(0.00505).margin(1e-5));
  CHECK(f.at(2, 0) == Approx(0.00497).margin(1e-5));
}

TEST_CASE("the four golden clips: features and recovered joints", "[features][golden]") {
  auto data = ego4o::test::shared_data_or_skip();
  if (!data) return;
  // Tolerances: golden/README.md "Suggested acceptance" (the reference's own float32 rounding reaches 2.5e-5 on
  // rot6d). The measured values are printed.
  for (const std::string name :
       {"012314_canonical", "012314_yaw137_shift", "012314_scale112_yaw-60", "012314_yaw137_noise3mm"}) {
    INFO(name);
    const std::string base = sample_dir(*data) + "golden/" + name;
    const auto input = load_joints(base + ".input_joints.npy");
    const auto want_f = load_features(base + ".features.npy");
    const auto want_j = load_joints(base + ".recovered_joints.npy");
    const auto e = features::FeatureExtractor().extract(input);
    REQUIRE(e.features.rows == 169);
    const auto g = diff(e.features, want_f, 0, 169);
    print(name + " features", g);
    CHECK(g.root_rot <= 2e-6);
    CHECK(g.root_lin <= 2e-6);
    CHECK(g.root_y <= 2e-6);
    CHECK(g.ric <= 1e-5);
    CHECK(g.rot <= 5e-5);
    CHECK(g.vel <= 1e-5);
    CHECK(g.contact_flips == 0);
    const double dj = max_joint_diff(features::recover_from_ric(e.features), want_j, 169);
    const double dj_ref = max_joint_diff(features::recover_from_ric(want_f), want_j, 169);
    std::printf("%-46s recovered joints %.1e m (from the golden features: %.1e m)\n", name.c_str(), dj, dj_ref);
    CHECK(dj <= 1e-5);
    CHECK(dj_ref <= 1e-5);

    // Round trip on the canonical joints: joints -> features -> joints.
    const auto back = features::recover_from_ric(e.features);
    core::JointSeq canon(169, 22);
    for (int t = 0; t < 169; ++t)
      for (int j = 0; j < 22; ++j) canon.at(t, j) = e.canonical.joints.at(t, j);
    const double mpjpe_mm = 1000 * core::mpjpe_m(back, canon);
    const double global_max = max_joint_diff(back, canon, 169);
    const double rot_max = max_joint_diff(features::recover_from_rot(e.features), canon, 169);
    std::printf("%-46s round trip MPJPE %.2e mm, global max %.1e m, via rot %.1e m\n", name.c_str(), mpjpe_mm,
                global_max, rot_max);
    CHECK(mpjpe_mm < 1.0);
    CHECK(global_max < 1e-5);
  }
}

TEST_CASE("retarget scale of the golden clips (golden/README.md)", "[features][golden]") {
  auto data = ego4o::test::shared_data_or_skip();
  if (!data) return;
  const std::string g = sample_dir(*data) + "golden/";
  double s = 0;
  features::uniform_skeleton(load_joints(g + "012314_scale112_yaw-60.input_joints.npy"), &s);
  CHECK(s == Approx(0.892857).margin(1e-6));
  const auto e = features::FeatureExtractor().extract(load_joints(g + "012314_yaw137_noise3mm.input_joints.npy"));
  CHECK(e.canonical.transform.scale == Approx(1.004397).margin(1e-6));
  // yaw137_shift: floor 0.2, frame-0 root at (1.3, -2.1), a yaw of -137 degrees undoes the +137.
  const auto t = features::canonicalize(load_joints(g + "012314_yaw137_shift.input_joints.npy")).transform;
  CHECK(t.offset_m.y() == Approx(0.2).margin(1e-5));
  CHECK(t.offset_m.x() == Approx(1.3).margin(1e-5));
  CHECK(t.offset_m.z() == Approx(-2.1).margin(1e-5));
  CHECK(2 * std::atan2(t.q_canon_world.y(), t.q_canon_world.w()) == Approx(-137.0 * M_PI / 180).margin(1e-4));
}

TEST_CASE("HumanML3D Std.npy is pooled per group with the §9 values", "[features][golden]") {
  auto data = ego4o::test::shared_data_or_skip();
  if (!data) return;
  const std::string h = sample_dir(*data) + "HumanML3D/";
  const auto s = features::FeatureStats::load_npy(h + "Mean.npy", h + "Std.npy");
  const double pooled[7] = {0.012826, 0.016927, 0.153766, 0.122244, 0.299692, 0.019470, 0.355933};
  for (int gi = 0; gi < 7; ++gi)
    for (int d = features::kStdGroups[gi].begin; d < features::kStdGroups[gi].end; ++d) {
      INFO("dim " << d);
      CHECK(s.std[d] == Approx(pooled[gi]).margin(1e-6));
    }
  CHECK(s.mean[3] == Approx(0.93855).margin(1e-5));
}
