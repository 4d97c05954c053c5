// Token layout and baseline inputs from raw IMU windows, absent sensors zeroed (inputs.h).
// libtorch first: its glog defines CHECK, and Catch's CHECK must be the one that stays defined.
#include <torch/torch.h>
#include <catch2/catch.hpp>

#include <limits>

#include "pipeline/capture/inputs.h"

using namespace ego4o;
using namespace ego4o::capture;

namespace {
constexpr core::ImuMask H = 1u << 0, LW = 1u << 1, RW = 1u << 2, LP = 1u << 3, RP = 1u << 4;
constexpr int kLW = 1;  // location index of LW (dataset order H, LW, RW, LP, RP)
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
