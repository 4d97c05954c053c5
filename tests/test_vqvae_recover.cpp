// Torch recover_from_ric against HumanML3D's reference joints (data), and MPJPE on hand-made cases (unit).
// libtorch first: its glog defines CHECK, and Catch's CHECK must be the one that stays defined.
#include <torch/torch.h>
// clang-format off
#include <catch2/catch.hpp>
// clang-format on

#include <filesystem>

#include "pipeline/core/npy.h"
#include "pipeline/model/recover.h"
#include "test_support.h"

using namespace ego4o;
using namespace ego4o::model;

namespace {
at::Tensor to_tensor(const core::NpyArray& a) {
  std::vector<float> v(a.data.begin(), a.data.end());
  return torch::tensor(v, torch::kFloat).view(a.shape);
}
}  // namespace

TEST_CASE("recover_from_ric reproduces new_joints/012314 from new_joint_vecs/012314", "[vqvae][recover][data]") {
  torch::set_num_threads(1);
  const auto data = test::shared_data_or_skip();
  if (!data) return;
  const auto dir = std::filesystem::path(*data) / "humanml3d-sample" / "HumanML3D";
  if (!std::filesystem::exists(dir / "new_joint_vecs" / "012314.npy")) {
    WARN("skipped: humanml3d-sample/HumanML3D/new_joint_vecs/012314.npy is absent");
    return;
  }
  const auto vecs = to_tensor(core::read_npy((dir / "new_joint_vecs" / "012314.npy").string()));
  const auto joints = to_tensor(core::read_npy((dir / "new_joints" / "012314.npy").string()));
  REQUIRE(vecs.sizes().vec() == std::vector<int64_t>{170, 263});
  REQUIRE(joints.sizes().vec() == std::vector<int64_t>{170, 22, 3});
  const auto j = recover_from_ric(vecs);
  REQUIRE(j.sizes() == joints.sizes());
  const double err = (j - joints).abs().max().item<double>();
  INFO("max |recovered - reference| = " << err << " m");
  CHECK(err <= 1e-5);
  // Batched input gives the same joints per window.
  const auto jb = recover_from_ric(torch::stack({vecs, vecs.flip(0)}));
  CHECK(torch::equal(jb[0], j));
  CHECK(torch::allclose(jb[1], recover_from_ric(vecs.flip(0))));
  // A corrupted yaw channel moves the joints: the comparison can fail.
  auto bad = vecs.clone();
  bad.select(1, 0).add_(0.01);
  CHECK((recover_from_ric(bad) - joints).abs().max().item<double>() > 1e-2);
}

TEST_CASE("recover_from_ric on hand-made features", "[vqvae][recover]") {
  // Constant forward root velocity, no yaw: the root moves +z by 0.1 per frame at height 0.9; a joint's
  // ric offset is carried along.
  auto f = torch::zeros({5, 263});
  f.select(1, 2).fill_(0.1f);
  f.select(1, 3).fill_(0.9f);
  f[0][4] = 0.2f;  // ric x of joint 1
  auto j = recover_from_ric(f);
  for (int t = 0; t < 5; ++t) {
    CHECK(j[t][0][0].item<float>() == Approx(0.0).margin(1e-6));
    CHECK(j[t][0][1].item<float>() == Approx(0.9));
    CHECK(j[t][0][2].item<float>() == Approx(0.1 * t));
  }
  CHECK(j[0][1][0].item<float>() == Approx(0.2));
  // A quarter turn of yaw (half-angle pi/4 in f0) between frames 0 and 1 rotates frame 1's ric x onto z:
  // qrot(q^-1, (0.2, 0, 0)) with q = (cos pi/4, 0, sin pi/4, 0) is a -90 degree turn about y: x -> +z.
  f = torch::zeros({2, 263});
  f[0][0] = static_cast<float>(M_PI / 4);
  f[1][4] = 0.2f;
  j = recover_from_ric(f);
  CHECK(j[1][1][0].item<float>() == Approx(0.0).margin(1e-6));
  CHECK(j[1][1][2].item<float>() == Approx(0.2));
  // Gradients flow back to the features.
  auto g = torch::randn({1, 8, 263}, torch::requires_grad());
  recover_from_ric(g).sum().backward();
  CHECK(g.grad().abs().sum().item<double>() > 0);
}

TEST_CASE("root-relative MPJPE", "[vqvae][recover]") {
  auto gt = torch::randn({2, 3, 22, 3});
  // A global shift is not an error; moving one joint by 22 mm gives 1 mm mean over 22 joints.
  auto pred = gt + torch::tensor({1.f, 2.f, 3.f});
  CHECK(mpjpe_per_frame_m(pred, gt).abs().max().item<double>() < 1e-5);
  pred[1][2][5][0] += 0.022f;
  const auto e = mpjpe_per_frame_m(pred, gt);
  CHECK(e.sizes().vec() == std::vector<int64_t>{2, 3});
  CHECK(e[1][2].item<double>() == Approx(0.001).epsilon(1e-3));
  CHECK(e[0][0].item<double>() == Approx(0.0).margin(1e-5));
}
