// Runtime refinement: Eq. 2's energy on exact synthetic IMUs, its gradient, L-BFGS on a tiny decoder, and the
// refined capture evaluation.
// libtorch first: its glog defines CHECK, and Catch's CHECK must be the one that stays defined.
#include <torch/torch.h>
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include "pipeline/capture/capture_eval.h"
#include "pipeline/capture/capture_model.h"
#include "pipeline/core/skeleton.h"
#include "pipeline/imu/imu.h"
#include "pipeline/refine/refine.h"
#include "test_encoder_support.h"
#include "test_motion_support.h"

using namespace ego4o;
using core::Mat3;
using core::Vec3;

namespace {

constexpr double kFps = 30.0;

// A walk-like motion on the SMPL rest skeleton at 30 fps: every limb and the spine swing, the root turns and
// moves, so accelerations and orientations are far from constant.
core::SmplMotion swinging_motion(int frames) {
  return test::motion_by_fk(frames, kFps, [](double s) {
    const double w = 2.0 * M_PI * 0.8;
    test::FkPose p;
    p.local[0] = core::rot_y(0.4 * s);
    p.local[1] = core::rot_x(0.5 * std::sin(w * s));
    p.local[2] = core::rot_x(-0.5 * std::sin(w * s));
    p.local[4] = core::rot_x(0.6 * (1 + std::sin(w * s + 1)));
    p.local[5] = core::rot_x(0.6 * (1 + std::sin(w * s + 2)));
    p.local[3] = core::rot_z(0.1 * std::sin(w * s));
    p.local[16] = core::rot_z(-1.0 + 0.3 * std::sin(w * s));
    p.local[17] = core::rot_z(1.0 + 0.3 * std::cos(w * s));
    p.local[18] = core::rot_y(0.8 * std::sin(w * s + 0.5));
    p.local[19] = core::rot_y(-0.8 * std::sin(w * s));
    p.local[15] = core::rot_x(0.2 * std::sin(0.5 * w * s));
    p.pelvis_m = Vec3(0.3 * std::sin(0.5 * s), 0.92 + 0.02 * std::sin(2 * w * s), 1.1 * s);
    return p;
  });
}

at::Tensor joints_tensor(const core::SmplMotion& m) {
  auto out = torch::zeros({1, m.frames(), core::kBodyJoints, 3}, torch::kDouble);
  auto a = out.accessor<double, 4>();
  for (int t = 0; t < m.frames(); ++t)
    for (int j = 0; j < core::kBodyJoints; ++j)
      for (int c = 0; c < 3; ++c) a[0][t][j][c] = m.joints.at(t, j)[c];
  return out;
}

// Raw dataset layout [1, T, 5, 12]: acc (3), R_world_sensor row-major (9).
at::Tensor imu_tensor(const imu::ImuTracks& tr) {
  auto out = torch::zeros({1, tr.frames, core::kNumImuLocations, 12}, torch::kDouble);
  auto a = out.accessor<double, 4>();
  for (int l = 0; l < core::kNumImuLocations; ++l) {
    for (int t = 0; t < tr.frames; ++t) {
      const auto& s = tr.sensor[static_cast<size_t>(l)];
      for (int c = 0; c < 3; ++c) a[0][t][l][c] = s.acc_world_mps2[static_cast<size_t>(t)][c];
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) a[0][t][l][3 + 3 * r + c] = s.R_world_sensor[static_cast<size_t>(t)](r, c);
    }
  }
  return out;
}

at::Tensor mask_of(std::initializer_list<int> present) {
  auto m = torch::zeros({1, core::kNumImuLocations}, torch::kDouble);
  for (int l : present) m[0][l] = 1.0;
  return m;
}

// IMU readings a sensor would give on decoded joints [B, T, 22, 3] (no rotations known): each limb sensor
// turned by the shortest rotation from its bone's rest direction onto the decoded bone, the head level;
// accelerations by the synthesis' own stencil (imu::stencil_acceleration) at the sites.
at::Tensor imu_from_joints(const at::Tensor& joints) {
  const auto j = joints.to(torch::kDouble).contiguous();
  const int64_t B = j.size(0), T = j.size(1);
  auto a = j.accessor<double, 4>();
  auto out = torch::zeros({B, T, core::kNumImuLocations, 12}, torch::kDouble);
  auto o = out.accessor<double, 4>();
  const int n = imu::stencil_frames(kFps);
  for (int64_t b = 0; b < B; ++b) {
    for (int l = 0; l < core::kNumImuLocations; ++l) {
      const auto& site = imu::sensor_sites()[static_cast<size_t>(l)];
      auto p = [&](int64_t t, int jj) { return Vec3(a[b][t][jj][0], a[b][t][jj][1], a[b][t][jj][2]); };
      std::vector<Vec3> sites;
      std::vector<Mat3> R;
      for (int64_t t = 0; t < T; ++t) {
        Mat3 Rt = Mat3::Identity();
        Vec3 ps = p(t, site.bone_joint);
        if (site.child_joint >= 0) {
          const Vec3 bone = p(t, site.child_joint) - p(t, site.bone_joint);
          Rt = Eigen::Quaterniond::FromTwoVectors(core::kSmplRestOffsets[site.child_joint], bone).toRotationMatrix();
          ps += site.along_bone * bone;
        }
        ps += Rt * site.offset_bone_m;
        sites.push_back(ps);
        R.push_back(Rt);
      }
      const auto acc = imu::stencil_acceleration(sites, kFps, n);
      for (int64_t t = 0; t < T; ++t) {
        for (int c = 0; c < 3; ++c) o[b][t][l][c] = acc[static_cast<size_t>(t)][c];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) o[b][t][l][3 + 3 * r + c] = R[static_cast<size_t>(t)](r, c);
      }
    }
  }
  return out;
}

// Latents -> decoded joints through the VQ-VAE's decoder, the path refine_latents optimises through.
refine::JointDecoder joint_decoder(const model::LoadedVqvae& vq) {
  return [m = vq.model](const at::Tensor& z) { return model::recover_from_ric(m->decode_latents(z)); };
}

// Latents of random code sequences [2 windows, 4 steps]: a motion the decoder reaches exactly.
at::Tensor random_code_latents(const model::LoadedVqvae& vq) {
  return vq.model->dequantize(
      torch::randint(0, vq.model->codebook_size(), {2, vq.model->num_parts(), 4}, torch::kLong));
}

// A tiny VQ-VAE decoder, frozen as refine_latents needs it, a motion it reaches exactly (random codes drawn after
// `seed`) and that motion's IMUs as a sensor would read them.
struct DecodedMotion {
  model::LoadedVqvae vq;
  refine::FrozenParameters frozen;
  refine::JointDecoder decode;
  at::Tensor z_true, imu;
  explicit DecodedMotion(uint64_t seed)
      : vq(test::tiny_vqvae(test::features_of(test::synthetic_dataset(4, 0, 16).train))),
        frozen(*vq.model),
        decode(joint_decoder(vq)) {
    torch::manual_seed(seed);
    z_true = random_code_latents(vq);
    torch::NoGradGuard ng;
    imu = imu_from_joints(decode(z_true)).to(torch::kFloat);
  }
};

// Autograd's gradient of the scalar f at x against central finite differences, at every stride-th element.
void check_gradient(const std::function<at::Tensor(const at::Tensor&)>& f, const at::Tensor& x, int64_t stride) {
  auto xg = x.clone().set_requires_grad(true);
  f(xg).backward();
  const auto grad = xg.grad();
  torch::NoGradGuard ng;
  const double eps = 1e-6;
  for (int64_t k = 0; k < x.numel(); k += stride) {
    auto xp = x.clone(), xm = x.clone();
    xp.view(-1)[k] += eps;
    xm.view(-1)[k] -= eps;
    const double fd = (f(xp).item<double>() - f(xm).item<double>()) / (2 * eps);
    const double an = grad.view(-1)[k].item<double>();
    INFO("element " << k << ": autograd " << an << ", finite differences " << fd);
    CHECK(an == Approx(fd).epsilon(1e-5).margin(1e-9));
  }
}

}  // namespace

TEST_CASE("refine energy: zero for the ground-truth motion with clean synthetic IMUs", "[refine]") {
  const auto motion = swinging_motion(40);
  const auto joints = joints_tensor(motion);
  const auto imu = imu_tensor(imu::synthesize(motion));
  const auto all = mask_of({0, 1, 2, 3, 4});
  const auto t = refine::energy_terms(joints, imu, all, kFps);
  CHECK(t.acc.item<double>() < 1e-20);
  CHECK(t.ori.item<double>() < 1e-20);
  // The thighs swing about the hip line and the head nods about the shoulder line, but SMPL's rest lines are
  // not exactly level or lateral, so a swing turns their horizontal projection by a fraction of a degree.
  CHECK(t.facing.item<double>() < 1e-4);

  // The decoded body turned about the vertical through its root, the sensors not: the head and pocket sensors
  // see the wrong facing (yaw 0.3 rad: 2 - 2 cos 0.3 per frame for a level line), the wrists have no facing term.
  auto turned = joints.clone();
  {
    const auto R = torch::tensor({std::cos(0.3), 0.0, std::sin(0.3), 0.0, 1.0, 0.0, -std::sin(0.3), 0.0, std::cos(0.3)},
                                 torch::kDouble)
                       .reshape({3, 3});
    const auto root = joints.select(2, 0).unsqueeze(2);
    turned = torch::matmul(joints - root, R.t()) + root;
  }
  const double level = 2.0 - 2.0 * std::cos(0.3);
  CHECK(refine::energy_terms(turned, imu, mask_of({3}), kFps).facing.item<double>() == Approx(level).epsilon(0.02));
  CHECK(refine::energy_terms(turned, imu, mask_of({3, 4}), kFps).facing.item<double>() ==
        Approx(2 * level).epsilon(0.02));
  CHECK(refine::energy_terms(turned, imu, mask_of({0}), kFps).facing.item<double>() > 0.5 * level);
  CHECK(refine::energy_terms(turned, imu, mask_of({1, 2}), kFps).facing.item<double>() == 0.0);
  // With a thigh sensor worn the head's line does not count, even where the thigh's sample dropped out; per-frame
  // masks: where the thigh is worn for half the frames, the head counts in the other half.
  CHECK(refine::energy_terms(turned, imu, mask_of({0, 3}), kFps).facing.item<double>() ==
        Approx(refine::energy_terms(turned, imu, mask_of({3}), kFps).facing.item<double>()));
  {
    auto lp_dropped = imu.clone();
    lp_dropped.narrow(1, 10, 5).select(2, 3).zero_();
    const double head_lp = refine::energy_terms(turned, lp_dropped, mask_of({0, 3}), kFps).facing.item<double>();
    const double lp_only = refine::energy_terms(turned, lp_dropped, mask_of({3}), kFps).facing.item<double>();
    CHECK(head_lp == Approx(lp_only));
    auto half_lp = mask_of({0, 3}).unsqueeze(1).expand({1, joints.size(1), 5}).clone();
    half_lp.narrow(1, 0, joints.size(1) / 2).select(2, 3).fill_(0.0);
    const auto head_t = refine::energy_terms(turned, imu, mask_of({0}), kFps).facing.item<double>();
    const auto lp_t = refine::energy_terms(turned, imu, mask_of({3}), kFps).facing.item<double>();
    CHECK(refine::energy_terms(turned, imu, half_lp, kFps).facing.item<double>() ==
          Approx(0.5 * head_t + 0.5 * lp_t).epsilon(0.05));
  }

  // A decoded hip line that stands almost vertical (the body on its side) while the pocket sensor says upright, its
  // small horizontal part across the measured one: the gradient stays bounded (the unit vector's would be about
  // 2 / |horizontal part| per frame, over the 40 frames' mean: 5e3 here) and is the energy's own, and tilting the
  // line does not lower the cost below what its yaw costs.
  {
    auto on_side = joints.clone();
    on_side.select(2, 1).copy_(on_side.select(2, 2) + torch::tensor({0.0, 0.12, 1e-5}, torch::kDouble));
    const auto facing = [&](const at::Tensor& x) {
      return refine::energy_terms(x, imu, mask_of({3}), kFps).facing.sum();
    };
    auto x = on_side.clone().set_requires_grad(true);
    const auto f = facing(x);
    f.backward();
    CHECK(std::isfinite(f.item<double>()));
    CHECK(torch::isfinite(x.grad()).all().item<bool>());
    CHECK(x.grad().abs().max().item<double>() < 20.0);
    check_gradient(facing, on_side, 5);
    auto tilted = turned.clone();  // the turned body's hip line raised by 30 degrees at its left end
    const auto hip = turned.select(2, 1) - turned.select(2, 2);
    tilted.select(2, 1).add_(torch::tensor({0.0, std::tan(M_PI / 6), 0.0}, torch::kDouble) * hip.norm(2, -1, true));
    CHECK(refine::energy_terms(tilted, imu, mask_of({3}), kFps).facing.item<double>() ==
          Approx(refine::energy_terms(turned, imu, mask_of({3}), kFps).facing.item<double>()));
  }

  // The left forearm bent away from what its sensor measured: only the sensors on it see it.
  auto bent = joints.clone();
  bent.select(2, 20).add_(torch::tensor({0.0, 0.05, 0.0}, torch::kDouble));
  const auto lw = refine::energy_terms(bent, imu, mask_of({1}), kFps);
  CHECK(lw.ori.item<double>() > 1e-3);
  CHECK(lw.acc.item<double>() < 1e-20);  // a constant offset is no acceleration
  const auto others = refine::energy_terms(bent, imu, mask_of({0, 2, 3, 4}), kFps);
  CHECK(others.ori.item<double>() < 1e-20);
  CHECK(others.acc.item<double>() < 1e-20);

  // A wrist that accelerates where its sensor did not.
  auto pushed = joints.clone();
  for (int64_t f = 0; f < joints.size(1); ++f) pushed[0][f][20][2] += 0.5 * std::pow(f / kFps, 2.0);
  const auto acc = refine::energy_terms(pushed, imu, mask_of({1}), kFps);
  CHECK(acc.acc.item<double>() > 1e-4);

  // An absent sensor contributes nothing, whatever its raw values hold.
  auto garbage = imu.clone();
  garbage.select(2, 2).normal_();
  const auto absent = refine::energy_terms(joints, garbage, mask_of({0, 1, 3, 4}), kFps);
  CHECK(absent.ori.item<double>() < 1e-20);
  CHECK(absent.acc.item<double>() < 1e-20);
  // A dropped sample (zeros, conventions.md "Missing sensors") of an active sensor measured nothing.
  auto dropped = imu.clone();
  dropped.select(1, 20).select(1, 1).zero_();
  CHECK(refine::energy_terms(joints, dropped, mask_of({1}), kFps).ori.item<double>() < 1e-20);
  CHECK(refine::energy_terms(joints, dropped, mask_of({1}), kFps).acc.item<double>() < 1e-20);
  // Per-frame masks: the same as per window when every frame agrees; a sensor present for half the frames
  // carries half its orientation term (a mean over all frames of a term that is constant here).
  const auto per_frame = mask_of({1, 3}).unsqueeze(1).expand({1, joints.size(1), 5}).contiguous();
  CHECK(refine::energy_terms(bent, imu, per_frame, kFps).ori.item<double>() ==
        Approx(refine::energy_terms(bent, imu, mask_of({1, 3}), kFps).ori.item<double>()));
  auto offset = joints.clone();
  offset.select(2, 20).add_(torch::tensor({0.0, 0.05, 0.0}, torch::kDouble));
  auto half = torch::zeros({1, joints.size(1), 5}, torch::kDouble);
  half.narrow(1, 0, joints.size(1) / 2).select(2, 1).fill_(1.0);
  const double full_ori = refine::energy_terms(offset, imu, mask_of({1}), kFps).ori.item<double>();
  const double half_ori = refine::energy_terms(offset, imu, half, kFps).ori.item<double>();
  CHECK(half_ori > 0.3 * full_ori);
  CHECK(half_ori < 0.7 * full_ori);

  refine::RefineConfig cfg;
  const double e = refine::energy(bent, imu, all, kFps, cfg).item<double>();
  const auto terms = refine::energy_terms(bent, imu, all, kFps);
  CHECK(e == Approx(cfg.lambda_acc * terms.acc.item<double>() + cfg.lambda_ori * terms.ori.item<double>()));
  cfg.lambda_facing = 0.5;
  const auto turned_terms = refine::energy_terms(turned, imu, all, kFps);
  CHECK(refine::energy(turned, imu, all, kFps, cfg).item<double>() ==
        Approx(cfg.lambda_acc * turned_terms.acc.item<double>() + cfg.lambda_ori * turned_terms.ori.item<double>() +
               0.5 * turned_terms.facing.item<double>()));
  CHECK_THROWS_WITH(refine::energy_terms(joints, imu.narrow(1, 0, 10), all, kFps), Catch::Contains("imu must be"));
  CHECK_THROWS_WITH(refine::energy_terms(joints, imu, torch::ones({1, 4}), kFps), Catch::Contains("active must be"));
}

TEST_CASE("refine energy: its gradient through a tiny decoder matches finite differences", "[refine]") {
  const auto ds = test::synthetic_dataset(4, 0, 16);
  auto vq = test::tiny_vqvae(test::features_of(ds.train));
  vq.model->to(torch::kDouble);
  const auto decode = joint_decoder(vq);
  const auto motion = swinging_motion(16);
  const auto imu = imu_tensor(imu::synthesize(motion));
  const auto active = mask_of({0, 1, 2, 3, 4});
  refine::RefineConfig cfg;
  cfg.lambda_acc = 0.5;  // the terms of a similar size, so each is checked
  cfg.lambda_facing = 0.5;
  torch::manual_seed(3);
  const auto z = torch::randn({1, vq.model->num_parts() * vq.model->code_dim(), 4}, torch::kDouble);
  check_gradient([&](const at::Tensor& x) { return refine::energy(decode(x), imu, active, kFps, cfg).sum(); }, z, 7);
}

TEST_CASE("refine_latents: L-BFGS brings a perturbed latent back to the energy of the motion", "[refine]") {
  const DecodedMotion m(7);
  const auto& decode = m.decode;
  const auto& z_true = m.z_true;
  const auto& imu = m.imu;
  const auto active = torch::ones({2, 5});
  refine::RefineConfig cfg;
  cfg.max_iters = 60;
  cfg.history = 20;
  const auto z0 = z_true + 0.5 * torch::randn(z_true.sizes());
  const auto z0_copy = z0.clone();
  refine::RefineStats st;
  const auto z = refine::refine_latents(decode, z0, imu, active, kFps, cfg, &st);
  CHECK(torch::equal(z0, z0_copy));  // the start is not modified
  CHECK_FALSE(z.requires_grad());
  CHECK(z.sizes() == z0.sizes());
  CHECK(st.windows == 2);
  CHECK(st.evaluations > 1);
  CHECK(st.evaluations <= cfg.max_iters * 5 / 4 + 25);  // max_eval, plus at most one line search's overrun
  CHECK(st.energy_before > 0);
  INFO("energy " << st.energy_before << " -> " << st.energy_after);
  CHECK(st.energy_after < 0.05 * st.energy_before);
  CHECK(st.seconds > 0);
  for (const auto& p : m.vq.model->parameters()) CHECK_FALSE(p.grad().defined());  // the decoder stayed frozen

  cfg.lambda_acc = -1;
  CHECK_THROWS_WITH(refine::refine_latents(decode, z0, imu, active, kFps, cfg), Catch::Contains("refine.lambda_acc"));
  cfg = {};
  cfg.max_iters = 0;
  CHECK_THROWS_WITH(cfg.validate(), Catch::Contains("refine.max_iters"));
  cfg = {};
  cfg.lambda_acc = cfg.lambda_ori = 0;
  CHECK_THROWS_WITH(cfg.validate(), Catch::Contains("all 0"));
  cfg.lambda_facing = 1;  // the facing term alone is something to fit
  CHECK_NOTHROW(cfg.validate());
  cfg.lambda_facing = -1;
  CHECK_THROWS_WITH(cfg.validate(), Catch::Contains("refine.lambda_facing"));
  cfg.lambda_facing = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH(cfg.validate(), Catch::Contains("refine.lambda_facing"));
}

TEST_CASE("refine smoothness: a change linear in time is free, a wobble is not, and the weight holds it back",
          "[refine]") {
  const auto joints = joints_tensor(swinging_motion(40));
  CHECK(refine::smoothness(joints, joints, kFps).item<double>() == 0.0);
  // The whole body moved by a constant offset plus a drift linear in time: no roughness at all.
  auto drift = joints.clone();
  for (int64_t f = 0; f < joints.size(1); ++f)
    drift.select(1, f).add_(torch::tensor({0.1 + 0.01 * f, 0.0, -0.003 * f}, torch::kDouble));
  CHECK(refine::smoothness(drift, joints, kFps).item<double>() < 1e-20);
  // The left wrist wobbling by +-1 cm from frame to frame: a second difference of 4 cm per frame^2, so
  // (0.04 x 900 / 30)^2 = 1.44 on one joint of 22, at every inner frame.
  auto wobble = joints.clone();
  for (int64_t f = 0; f < joints.size(1); ++f) wobble[0][f][20][1] += (f % 2 == 0 ? 0.01 : -0.01);
  CHECK(refine::smoothness(wobble, joints, kFps).item<double>() == Approx(1.44 / 22.0));
  CHECK_THROWS_WITH(refine::smoothness(joints, joints.narrow(1, 0, 10), kFps), Catch::Contains("same shape"));
  {  // its gradient in the joints against finite differences
    torch::manual_seed(5);
    const auto x0 = joints.narrow(1, 0, 8).contiguous();
    const auto x = x0 + 0.01 * torch::randn({1, 8, 22, 3}, torch::kDouble);
    check_gradient([&](const at::Tensor& y) { return refine::smoothness(y, x0, kFps).sum(); }, x, 13);
  }

  // Through the tiny decoder: from the same start, a heavy smoothness weight ends with a smoother change than
  // the seed's energy alone, and the start costs the same (no change yet, no roughness).
  const DecodedMotion m(11);
  const auto& decode = m.decode;
  const auto& z_true = m.z_true;
  const auto& imu = m.imu;
  const auto z0 = z_true + 0.5 * torch::randn(z_true.sizes());
  at::Tensor start;
  {
    torch::NoGradGuard ng;
    start = decode(z0);
  }
  const auto active = torch::ones({2, 5});
  refine::RefineConfig cfg;
  cfg.max_iters = 30;
  cfg.history = 20;
  refine::RefineStats plain_st, smooth_st;
  const auto z_plain = refine::refine_latents(decode, z0, imu, active, kFps, cfg, &plain_st);
  cfg.lambda_smooth = 100.0;
  const auto z_smooth = refine::refine_latents(decode, z0, imu, active, kFps, cfg, &smooth_st);
  CHECK(smooth_st.energy_before == Approx(plain_st.energy_before));
  torch::NoGradGuard ng;
  const double rough_plain = refine::smoothness(decode(z_plain), start, kFps).sum().item<double>();
  const double rough_smooth = refine::smoothness(decode(z_smooth), start, kFps).sum().item<double>();
  INFO("roughness of the change: " << rough_plain << " without the term, " << rough_smooth << " with it");
  CHECK(rough_plain > 0);
  CHECK(rough_smooth < 0.5 * rough_plain);
  CHECK(smooth_st.energy_after < smooth_st.energy_before);

  cfg.lambda_smooth = -1;
  CHECK_THROWS_WITH(cfg.validate(), Catch::Contains("refine.lambda_smooth"));
  cfg.lambda_smooth = std::nan("");
  CHECK_THROWS_WITH(cfg.validate(), Catch::Contains("refine.lambda_smooth"));
}

TEST_CASE("FrozenParameters turns gradients off for its lifetime and restores each flag", "[refine]") {
  torch::nn::Linear lin(3, 2);
  lin->bias.set_requires_grad(false);
  {
    refine::FrozenParameters frozen(*lin);
    CHECK_FALSE(lin->weight.requires_grad());
    CHECK_FALSE(lin->bias.requires_grad());
  }
  CHECK(lin->weight.requires_grad());
  CHECK_FALSE(lin->bias.requires_grad());
}

TEST_CASE("a refined capture evaluation: lower energy, the cost reported, encoder models only", "[refine]") {
  const auto ds = test::synthetic_dataset(4, 3, 16);
  auto vq = test::tiny_vqvae(test::features_of(ds.train));
  auto m = test::tiny_encoder_model(vq);
  m.encoder->train();  // both modes must come back as they were
  m.vqvae->train();
  capture::CaptureEvalOptions opt;
  opt.setups = capture::parse_setups("LW,all");
  const auto plain = capture::evaluate_capture(m, ds.val, kFps, opt);
  opt.refine = refine::RefineConfig{};
  opt.refine->max_iters = 10;
  const auto refined = capture::evaluate_capture(m, ds.val, kFps, opt);
  CHECK(refined.model.find("refined (10 L-BFGS iterations at most)") != std::string::npos);
  CHECK(refined.refine_stats.windows == 2 * 3);  // every setup's windows
  CHECK(refined.refine_stats.energy_after < refined.refine_stats.energy_before);
  CHECK(refined.setups[0].mpjpe_mm != plain.setups[0].mpjpe_mm);
  const auto j = refined.to_json();
  CHECK(j["refine"]["config"]["max_iters"] == 10);
  CHECK(j["refine"]["cost"]["windows"] == 6);
  CHECK(j["refine"]["cost"]["ms_per_window"].get<double>() > 0);
  CHECK(refined.to_markdown().find("refinement: energy") != std::string::npos);
  CHECK(plain.to_json().count("refine") == 0);
  auto extra = opt;
  extra.refine->lambda_acc = 0.1;
  extra.refine->lambda_ori = 0.5;
  extra.refine->lambda_facing = 0.5;
  extra.refine->lambda_smooth = 0.03;
  extra.setups = capture::parse_setups("LP");
  const auto with_terms = capture::evaluate_capture(m, ds.val, kFps, extra);
  CHECK(with_terms.model.find("refined (10 L-BFGS iterations at most, acceleration 0.1, orientation 0.5, facing 0.5, "
                              "smoothness 0.03)") != std::string::npos);
  CHECK(with_terms.to_json()["refine"]["config"]["lambda_facing"] == 0.5);
  CHECK(with_terms.to_json()["refine"]["config"]["lambda_smooth"] == 0.03);
  CHECK(m.encoder->is_training());
  CHECK(m.vqvae->is_training());
  for (const auto& p : m.vqvae->parameters()) CHECK(p.requires_grad());

  // The optimiser starts from the model's decoding at its code temperature.
  opt.decoding = capture::CodeDecoding::kExpected;
  const auto cool = capture::evaluate_capture(m, ds.val, kFps, opt);
  m.code_temperature = 4.0;
  const auto warm = capture::evaluate_capture(m, ds.val, kFps, opt);
  CHECK(warm.refine_stats.energy_before != cool.refine_stats.energy_before);
  CHECK(warm.to_json()["code_temperature"] == 4.0);

  capture::CaptureModel base;
  base.kind = capture::CaptureKind::kBaseline;
  CHECK_THROWS_WITH(capture::evaluate_capture(base, ds.val, kFps, opt), Catch::Contains("needs an encoder model"));
}
