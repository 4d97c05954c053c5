// Token layout and baseline inputs from raw IMU windows, absent sensors zeroed (inputs.h).
// libtorch first: its glog defines CHECK, and Catch's CHECK must be the one that stays defined.
#include <torch/torch.h>
#include <catch2/catch.hpp>

#include <limits>

#include "pipeline/capture/inputs.h"
#include "pipeline/core/skeleton.h"
#include "pipeline/dataset/builder.h"
#include "pipeline/features/humanml3d.h"
#include "pipeline/features/mirror.h"
#include "pipeline/imu/synthesize.h"
#include "test_motion_support.h"

using namespace ego4o;
using namespace ego4o::capture;

namespace {
constexpr core::ImuMask H = 1u << 0, LW = 1u << 1, RW = 1u << 2, LP = 1u << 3, RP = 1u << 4;
constexpr int kLW = 1;  // location index of LW (dataset order H, LW, RW, LP, RP)

// An asymmetric motion by forward kinematics (left arm raised and swinging, right knee bent, turning and
// travelling), so that a wrong partner, sign or site shows in its IMUs.
core::SmplMotion lopsided_motion(int frames, double fps) {
  return test::motion_by_fk(frames, fps, [](double s) {
    test::FkPose p;
    p.local[0] = core::rot_y(0.3 + 0.8 * s) * core::rot_x(0.1 * std::sin(5 * s));
    p.local[core::kLShoulder] = core::rot_z(-0.4) * core::rot_x(0.9 * std::sin(4 * s));
    p.local[core::kLElbow] = core::rot_y(0.9 + 0.3 * std::sin(6 * s));
    p.local[core::kRShoulder] = core::rot_z(1.1);
    p.local[core::kRHip] = core::rot_x(-0.6 * std::sin(3 * s));
    p.local[core::kRKnee] = core::rot_x(0.7);
    p.local[core::kNeck] = core::rot_y(0.4 * std::sin(2 * s)) * core::rot_z(0.2);
    p.pelvis_m = core::Vec3(0.4 * s, 0.95, 0.9 * s * s);
    return p;
  });
}

// ImuTracks -> [1, T, 5, 12] in the dataset's raw layout (acc, then R row-major).
at::Tensor raw_imu(const imu::ImuTracks& tracks) {
  auto out = torch::zeros({1, tracks.frames, 5, 12}, torch::kDouble);
  auto a = out.accessor<double, 4>();
  for (int l = 0; l < 5; ++l)
    for (int t = 0; t < tracks.frames; ++t) {
      const auto& s = tracks.sensor[static_cast<size_t>(l)];
      for (int c = 0; c < 3; ++c) a[0][t][l][c] = s.acc_world_mps2[static_cast<size_t>(t)][c];
      for (int r = 0; r < 9; ++r) a[0][t][l][3 + r] = s.R_world_sensor[static_cast<size_t>(t)](r / 3, r % 3);
    }
  return out;
}

}  // namespace

TEST_CASE("a known value lands at the documented token position; the root slot is zero", "[tokens]") {
  auto imu = torch::zeros({2, 8, 5, 12});
  // Window 1, frame 5 = step 1, frame 1 of the step; LW -> slot 2.
  imu[1][5][kLW][0] = 3.0;       // acc x -> value f*9 + 0, divided by 30
  imu[1][5][kLW][2] = -6.0;      // acc z
  imu[1][5][kLW][3 + 1] = 0.5;   // R(0,1) -> 6D rows value 3 + 1
  imu[1][5][kLW][3 + 5] = 0.25;  // R(1,2) -> value 3 + 5
  imu[1][5][kLW][3 + 6] = 0.75;  // R(2,0): the third row is not in the 6D
  const auto tok = build_imu_tokens(imu, std::vector<core::ImuMask>{core::kAllImus, core::kAllImus});
  REQUIRE(tok.sizes() == at::IntArrayRef({2, 2, 6, 36}));
  const int slot = core::slot_of(core::ImuLocation::LW);
  REQUIRE(slot == 2);
  CHECK(tok[1][1][slot][token_value_index(1, 0)].item<float>() == Approx(0.1));
  CHECK(tok[1][1][slot][token_value_index(1, 2)].item<float>() == Approx(-0.2));
  CHECK(tok[1][1][slot][token_value_index(1, 4)].item<float>() == Approx(0.5));
  CHECK(tok[1][1][slot][token_value_index(1, 8)].item<float>() == Approx(0.25));
  // Nothing else is nonzero, and 0.75 appears nowhere.
  CHECK(torch::count_nonzero(tok).item<int64_t>() == 4);
  CHECK((tok == 0.75f).sum().item<int64_t>() == 0);
  CHECK(tok.select(2, 0).abs().max().item<float>() == 0.f);

  // The sequence the encoder builds: text 0, image 1, slot s of step t at 2 + 6t + s (224 for 37 steps).
  STATIC_REQUIRE(sequence_position(0, 0) == 2);
  STATIC_REQUIRE(sequence_position(1, 2) == 10);
  STATIC_REQUIRE(sequence_position(36, 5) + 1 == 224);
}

TEST_CASE("every location maps to slot location + 1, frame-major 4 x 9", "[tokens]") {
  auto imu = torch::zeros({1, 4, 5, 12});
  for (int f = 0; f < 4; ++f)
    for (int l = 0; l < 5; ++l) imu[0][f][l][3] = 100 * (l + 1) + f;  // R(0,0) tagged by location and frame
  const auto tok = build_imu_tokens(imu, std::vector<core::ImuMask>{core::kAllImus});
  for (int f = 0; f < 4; ++f)
    for (int l = 0; l < 5; ++l) CHECK(tok[0][0][l + 1][f * 9 + 3].item<float>() == float(100 * (l + 1) + f));
}

TEST_CASE("an absent IMU's slot is zero whatever its raw input held", "[tokens]") {
  auto imu = torch::full({1, 8, 5, 12}, 7.0f);
  imu[0][3][kLW][4] = std::numeric_limits<float>::quiet_NaN();
  imu[0][2][4][0] = std::numeric_limits<float>::infinity();  // RP
  const auto tok = build_imu_tokens(imu, std::vector<core::ImuMask>{H | RW});
  REQUIRE(torch::isfinite(tok).all().item<bool>());
  CHECK(tok.select(2, 0).abs().max().item<float>() == 0.f);  // root
  CHECK(tok.select(2, 2).abs().max().item<float>() == 0.f);  // LW absent (held NaN)
  CHECK(tok.select(2, 4).abs().max().item<float>() == 0.f);  // LP absent
  CHECK(tok.select(2, 5).abs().max().item<float>() == 0.f);  // RP absent (held inf)
  CHECK(tok.select(2, 1).min().item<float>() > 0.f);         // H present: acc 7/30 and R 7
  CHECK(tok[0][0][3][3].item<float>() == 7.f);               // RW present
  CHECK(tok[0][0][3][0].item<float>() == Approx(7.0 / 30));

  const auto x = build_baseline_inputs(imu, mask_tensor({H | RW}));
  REQUIRE(x.sizes() == at::IntArrayRef({1, 8, 60}));
  REQUIRE(torch::isfinite(x).all().item<bool>());
  // acc block 0..14 (location-major), rotations 15..59.
  CHECK(x[0][0][0].item<float>() == Approx(7.0 / 30));              // H acc x
  CHECK(x[0][0][3].item<float>() == 0.f);                           // LW acc x
  CHECK(x[0][0][6].item<float>() == Approx(7.0 / 30));              // RW acc x
  CHECK(x.narrow(2, 15 + 9, 9).abs().max().item<float>() == 0.f);   // LW rotation
  CHECK(x.narrow(2, 15 + 18, 9).min().item<float>() == 7.f);        // RW rotation
  CHECK(x.narrow(2, 15 + 36, 9).abs().max().item<float>() == 0.f);  // RP rotation
}

TEST_CASE("the active set can differ between samples and between frames", "[tokens]") {
  const auto imu = torch::ones({3, 8, 5, 12});
  const auto tok = build_imu_tokens(imu, std::vector<core::ImuMask>{LW, RP | H, core::kAllImus});
  auto slot_on = [&](int b, int slot) { return tok[b].select(1, slot).abs().sum().item<float>() > 0; };
  CHECK(slot_on(0, 2));
  CHECK_FALSE(slot_on(0, 1));
  CHECK_FALSE(slot_on(0, 5));
  CHECK(slot_on(1, 1));
  CHECK(slot_on(1, 5));
  CHECK_FALSE(slot_on(1, 2));
  for (int s = 1; s < 6; ++s) CHECK(slot_on(2, s));

  // Per-frame mask: LW drops out from frame 4 on, so only the first step carries it.
  auto active = torch::ones({1, 8, 5});
  active.narrow(1, 4, 4).select(2, kLW).zero_();
  const auto t2 = build_imu_tokens(torch::ones({1, 8, 5, 12}), active);
  CHECK(t2[0][0][2].abs().sum().item<float>() > 0);
  CHECK(t2[0][1][2].abs().sum().item<float>() == 0);
  CHECK(t2[0][1][3].abs().sum().item<float>() > 0);
}

TEST_CASE("bad shapes are rejected with a clear message", "[tokens]") {
  CHECK_THROWS_WITH(build_imu_tokens(torch::zeros({1, 6, 5, 12}), mask_tensor({LW})), Catch::Contains("multiple of 4"));
  CHECK_THROWS_WITH(build_imu_tokens(torch::zeros({1, 8, 6, 12}), mask_tensor({LW})), Catch::Contains("[B, T, 5, 12]"));
  CHECK_THROWS_WITH(build_imu_tokens(torch::zeros({2, 8, 5, 12}), mask_tensor({LW})), Catch::Contains("active"));
  CHECK(mask_tensor({LW | RP}).equal(torch::tensor({{0.f, 1.f, 0.f, 0.f, 1.f}})));
}

TEST_CASE("the mirror of a window's IMUs is what the mirrored motion's sensors measure", "[tokens][mirror]") {
  const auto motion = lopsided_motion(40, 60.0);
  const auto direct = raw_imu(imu::synthesize(motion));
  const auto mirrored = raw_imu(imu::synthesize(dataset::mirror_motion(motion)));
  REQUIRE(direct.sub(mirrored).abs().max().item<double>() > 0.1);  // the motion is not its own mirror
  CHECK(mirror_imu(direct).sub(mirrored).abs().max().item<double>() < 1e-9);
  CHECK(torch::equal(mirror_imu(mirror_imu(direct)), direct));

  // The joints: mirror_joint_positions is features::mirror_joints on a tensor.
  auto joints = torch::zeros({40, 22, 3}, torch::kDouble);
  auto acc = joints.accessor<double, 3>();
  const auto mj = features::mirror_joints(motion.joints);
  for (int t = 0; t < 40; ++t)
    for (int j = 0; j < 22; ++j)
      for (int c = 0; c < 3; ++c) acc[t][j][c] = motion.joints.at(t, j)[c];
  const auto mt = mirror_joint_positions(joints);
  for (int t = 0; t < 40; t += 13)
    for (int j = 0; j < 22; ++j)
      for (int c = 0; c < 3; ++c) CHECK(mt[t][j][c].item<double>() == mj.at(t, j)[c]);
  CHECK(torch::equal(mirror_joint_positions(mt), joints));
}

TEST_CASE("the mirrored active set swaps each wrist and pocket with its partner; bad shapes are named", "[mirror]") {
  CHECK(torch::equal(mirror_active(mask_tensor({H | LW | RP, LW | RW})), mask_tensor({H | RW | LP, LW | RW})));
  const auto per_frame = mask_tensor({LP, RP}).unsqueeze(0);  // [1, T=2, 5]
  CHECK(torch::equal(mirror_active(per_frame), mask_tensor({RP, LP}).unsqueeze(0)));
  CHECK_THROWS_WITH(mirror_imu(torch::zeros({1, 4, 5, 9})), Catch::Contains("[.., 5, 12]"));
  CHECK_THROWS_WITH(mirror_active(torch::zeros({2, 4})), Catch::Contains("[.., 5]"));
  CHECK_THROWS_WITH(mirror_joint_positions(torch::zeros({4, 24, 3})), Catch::Contains("[.., 22, 3]"));
}

TEST_CASE("a body on the target skeleton, mirrored and back, keeps the target's bone lengths", "[mirror]") {
  // HumanML3D's target skeleton is not symmetric (left and right bones differ by up to 9 mm), so the mirror
  // alone swaps lengths between partners; restore_mirrored_bone_lengths gives each bone its own back.
  const auto& target = features::target_skeleton_joints_m();
  auto joints = torch::zeros({2, 22, 3}, torch::kDouble);
  for (int t = 0; t < 2; ++t)
    for (int j = 0; j < 22; ++j)
      for (int c = 0; c < 3; ++c) joints[t][j][c] = target[static_cast<size_t>(j)][c] + 0.3 * t;
  auto bone_lengths = [](const at::Tensor& x) {
    std::vector<at::Tensor> b;
    for (int j = 1; j < 22; ++j) b.push_back((x.select(-2, j) - x.select(-2, core::kSmplParents[j])).norm(2, -1));
    return torch::stack(b, -1);
  };
  const auto mirrored = mirror_joint_positions(joints);
  REQUIRE((bone_lengths(mirrored) - bone_lengths(joints)).abs().max().item<double>() > 0.004);
  const auto restored = restore_mirrored_bone_lengths(mirrored);
  CHECK((bone_lengths(restored) - bone_lengths(joints)).abs().max().item<double>() < 1e-6);
  CHECK(torch::equal(restored.select(-2, 0), mirrored.select(-2, 0)));  // the pelvis stays
  // Each bone keeps the mirrored direction.
  for (int j = 1; j < 22; ++j) {
    const int p = core::kSmplParents[j];
    const auto a = restored.select(-2, j) - restored.select(-2, p), b = mirrored.select(-2, j) - mirrored.select(-2, p);
    CHECK(torch::allclose(a / a.norm(2, -1, true), b / b.norm(2, -1, true), 1e-9, 1e-12));
  }
  CHECK_THROWS_WITH(restore_mirrored_bone_lengths(torch::zeros({3, 21, 3})), Catch::Contains("[.., 22, 3]"));
}
