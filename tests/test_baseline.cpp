// The IMUPoser baseline: shapes, overfitting one batch, training and its model directory.
// libtorch first: its glog defines CHECK, and Catch's CHECK must be the one that stays defined.
#include <torch/torch.h>
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "pipeline/capture/baseline.h"
#include "pipeline/capture/capture_model.h"
#include "pipeline/capture/inputs.h"
#include "pipeline/capture/train_capture.h"
#include "pipeline/core/npy.h"
#include "test_encoder_support.h"
#include "test_support.h"

using namespace ego4o;
using namespace ego4o::capture;
namespace fs = std::filesystem;

namespace {
BaselineConfig tiny_baseline() {
  auto c = default_baseline_config();
  c.name = "tiny";
  c.hidden = 64;
  c.input_dropout = 0.0;
  c.train.batch = 4;
  c.train.steps = 4;
  c.train.log_every = 2;
  c.train.checkpoint_every = 0;
  return c;
}
}  // namespace

TEST_CASE("the baseline maps [B, T, 60] to [B, T, 263] with IMUPoser's sizes", "[baseline]") {
  auto c = default_baseline_config();
  CHECK(c.train.lr == Approx(3e-4));
  ImuPoserBaseline net(c);
  // Linear 60->512, 2-layer BiLSTM 512 (4 gate blocks per direction and layer), Linear 1024->263.
  const int64_t lstm = 2 * (4 * 512 * (512 + 512) + 8 * 512) + 2 * (4 * 512 * (1024 + 512) + 8 * 512);
  CHECK(net->parameter_count() == 60 * 512 + 512 + lstm + 1024 * 263 + 263);
  net->eval();
  const auto y = net->forward(torch::randn({2, 12, 60}));
  CHECK(y.sizes() == at::IntArrayRef({2, 12, 263}));
  CHECK_THROWS_WITH(net->forward(torch::randn({2, 12, 59})), Catch::Contains("[B, T, 60]"));
}

TEST_CASE("the baseline overfits one batch", "[baseline]") {
  const auto ds = test::synthetic_dataset(4, 0, 16);
  const auto feats = test::features_of(ds.train);
  const auto imu = torch::from_blob(const_cast<float*>(ds.train.imu.data()), {4, 16, 5, 12}, torch::kFloat);
  const auto x = build_baseline_inputs(imu, mask_tensor({0x1f, 0x3, 0x10, 0x6}));
  torch::manual_seed(3);
  ImuPoserBaseline net(tiny_baseline());
  net->train();
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(3e-3));
  double first = 0, last = 0;
  for (int i = 0; i < 300; ++i) {
    const auto loss = torch::mse_loss(net->forward(x), feats);
    if (i == 0) first = loss.item<double>();
    last = loss.item<double>();
    adam.zero_grad();
    loss.backward();
    adam.step();
  }
  INFO("MSE " << first << " -> " << last);
  CHECK(last < first / 10.0);
}

TEST_CASE("train_baseline writes a flat model directory that loads in one call", "[baseline]") {
  const auto ds = test::synthetic_dataset(8, 4, 16);
  CaptureTrainOptions opt;
  opt.console = false;
  opt.out_dir = test::temp_dir("baseline_train").string();
  const auto res = train_baseline(tiny_baseline(), ds, opt);
  REQUIRE(res.finished);
  CHECK(res.loss.size() == 4);
  CHECK(res.val.windows == 4);
  for (const char* f : {"model.json", "config.yaml", "weights.pt", "mean.npy", "std.npy", "train.log"}) {
    CHECK(fs::exists(fs::path(opt.out_dir) / f));
  }
  const auto m = load_capture_model(opt.out_dir);
  CHECK(m->kind == CaptureKind::kBaseline);
  CHECK(m->frames_multiple() == 1);
  CHECK_THROWS_WITH(find_vqvae_dir(opt.out_dir), Catch::Contains("no VQ-VAE"));
  const auto imu = torch::from_blob(const_cast<float*>(ds.val.imu.data()), {4, 16, 5, 12}, torch::kFloat);
  const auto active = mask_tensor({0x1f, 0x2, 0x9, 0x14});
  CHECK(torch::equal(predict_features(*res.model, imu, active), predict_features(*m, imu, active)));
  CHECK_THROWS_WITH(load_capture_model(test::temp_dir("baseline_empty").string()), Catch::Contains("model.json"));
  std::vector<float> stdv(263, 1.0f);
  stdv[100] = -1.0f;
  core::write_npy_f32((fs::path(opt.out_dir) / "std.npy").string(), {263}, stdv);
  CHECK_THROWS_WITH(load_capture_model(opt.out_dir), Catch::Contains("std.npy") && Catch::Contains("value 100"));
  std::ofstream(fs::path(opt.out_dir) / "model.json") << R"({"kind": 5})";
  CHECK_THROWS_WITH(load_capture_model(opt.out_dir), Catch::Contains("model.json") && Catch::Contains("string"));
}

TEST_CASE("the baseline keeps and ships the same weight average as the encoder", "[baseline]") {
  const auto ds = test::synthetic_dataset(8, 4, 16);
  CaptureTrainOptions opt;
  opt.console = false;
  opt.out_dir = test::temp_dir("baseline_train_plain").string();
  const auto plain = train_baseline(tiny_baseline(), ds, opt);
  auto cfg = tiny_baseline();
  cfg.train.weight_ema = 0.5;
  cfg.train.weight_ema_start = 2;
  cfg.train.val_every = 3;
  opt.out_dir = test::temp_dir("baseline_train_ema").string();
  const auto res = train_baseline(cfg, ds, opt);
  REQUIRE(res.finished);
  CHECK(res.loss == plain.loss);  // the average leaves training alone
  CHECK(res.ema_updates == 3);    // steps 2..4
  const auto m = load_capture_model(opt.out_dir);
  CHECK(m->info["training"]["weight_ema"]["updates"] == 3);
  CHECK(m->info["training"]["final"] == m->info["training"]["validation"].back()["weight_ema"]);
  const auto imu = torch::from_blob(const_cast<float*>(ds.val.imu.data()), {4, 16, 5, 12}, torch::kFloat);
  const auto active = mask_tensor({0x1f, 0x2, 0x9, 0x14});
  // The trained weights end where the plain run's do; what was written is something else: the average.
  CHECK_FALSE(torch::equal(predict_features(*plain.model, imu, active), predict_features(*m, imu, active)));
}

TEST_CASE("the baseline trains on the same extra pools as the encoder", "[baseline]") {
  const auto ds = test::synthetic_dataset(8, 4, 16);
  const auto extra = test::synthetic_extra_dataset(12, 8);
  auto cfg = tiny_baseline();
  cfg.train.steps = 10;
  CaptureTrainOptions opt;
  opt.console = false;
  opt.extra_train = {&extra};
  opt.out_dir = test::temp_dir("baseline_train_pools").string();
  const auto res = train_baseline(cfg, ds, opt);
  REQUIRE(res.finished);
  REQUIRE(res.pool_steps.size() == 2);
  CHECK(res.pool_steps[0] + res.pool_steps[1] == 10);
  CHECK(res.pool_steps[1] > 0);
  CHECK(res.model->info["training"]["extra_train"][0]["train_windows"] == 12);
}
