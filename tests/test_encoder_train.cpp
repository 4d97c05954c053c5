// train_encoder end to end on a tiny synthetic dataset: model directory, load in one call, resume = uninterrupted run.
// libtorch first: its glog defines CHECK, and Catch's CHECK must be the one that stays defined.
#include <torch/torch.h>
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "pipeline/capture/capture_model.h"
#include "pipeline/capture/inputs.h"
#include "pipeline/capture/train_capture.h"
#include "test_encoder_support.h"
#include "test_support.h"

using namespace ego4o;
using namespace ego4o::capture;
namespace fs = std::filesystem;

namespace {

EncoderConfig tiny_config() {
  EncoderConfig c;
  c.name = "tiny";
  c.d_model = 32;
  c.layers1 = 1;
  c.ffn1 = 64;
  c.width2 = 16;
  c.layers2 = 1;
  c.ffn2 = 32;
  c.max_token_steps = 8;
  c.dropout = 0.1;  // exercises the RNG in the resume check
  c.train.batch = 4;
  c.train.steps = 6;
  c.train.lr = 1e-3;
  c.train.lr_schedule = "cosine";  // the resume check then also pins the schedule to the step
  c.train.lr_min = 1e-4;
  c.train.log_every = 2;
  c.train.val_every = 3;
  c.train.checkpoint_every = 0;
  c.train.seed = 99;
  return c;
}

std::vector<at::Tensor> weights(MultiModalEncoderImpl& m) {
  std::vector<at::Tensor> w;
  for (const auto& p : m.parameters()) w.push_back(p.detach().clone());
  return w;
}

}  // namespace

TEST_CASE("train_encoder writes a self-describing model directory that loads in one call", "[train]") {
  const auto ds = test::synthetic_dataset(8, 4, 16);
  const auto vq = test::tiny_vqvae(test::features_of(ds.train));
  const auto dir = test::temp_dir("encoder_train_a");
  CaptureTrainOptions opt;
  opt.out_dir = dir.string();
  opt.console = false;
  const auto res = train_encoder(tiny_config(), vq, ds, opt);
  REQUIRE(res.finished);
  CHECK(res.step == 6);
  CHECK(res.loss.size() == 6);
  CHECK(res.val.windows == 4);
  CHECK(res.val.mpjpe_mm > 0);
  CHECK(res.history.size() >= 2);
  for (const char* f : {"model.json", "encoder/config.yaml", "encoder/weights.pt", "vqvae/model.json",
                        "vqvae/weights.pt", "vqvae/mean.npy", "train.log"}) {
    CHECK(fs::exists(dir / f));
  }
  CHECK_FALSE(fs::exists(dir / "checkpoint"));
  std::ifstream log((dir / "train.log").string());
  const std::string log_text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  CHECK(log_text.find("step 6/6") != std::string::npos);
  CHECK(log_text.find("eta") != std::string::npos);
  CHECK(log_text.find("val step") != std::string::npos);

  const auto m = load_capture_model(dir.string());
  CHECK(m->kind == CaptureKind::kEncoder);
  CHECK(m->info["kind"] == "encoder");
  CHECK(m->info["training"]["dataset_manifest_sha256"] == "synthetic");
  CHECK(m->info["vqvae"]["weights_fnv1a64"].get<std::string>().size() == 16);
  CHECK(m->info["training"]["final"].contains("mpjpe_mm"));
  CHECK(find_vqvae_dir(dir.string()) == (dir / "vqvae").string());
  CHECK(find_vqvae_dir((dir / "vqvae").string()) == (dir / "vqvae").string());
  CHECK_NOTHROW(model::load_vqvae(find_vqvae_dir(dir.string())));

  // The loaded model predicts what the trained one does.
  const auto imu = torch::from_blob(const_cast<float*>(ds.val.imu.data()), {4, 16, 5, 12}, torch::kFloat);
  const auto active = mask_tensor({0x1f, 0x2, 0x9, 0x14});
  const auto a = predict_features(*res.model, imu, active);
  const auto b = predict_features(*m, imu, active);
  REQUIRE(a.sizes() == at::IntArrayRef({4, 16, 263}));
  CHECK(torch::equal(a, b));
}

TEST_CASE("a stopped and resumed encoder run ends with the uninterrupted run's weights", "[train]") {
  const auto ds = test::synthetic_dataset(8, 4, 16);
  const auto vq = test::tiny_vqvae(test::features_of(ds.train));
  CaptureTrainOptions opt;
  opt.console = false;
  opt.out_dir = test::temp_dir("encoder_train_full").string();
  const auto full = train_encoder(tiny_config(), vq, ds, opt);

  opt.out_dir = test::temp_dir("encoder_train_resumed").string();
  opt.stop_at_step = 3;
  const auto part = train_encoder(tiny_config(), vq, ds, opt);
  REQUIRE_FALSE(part.finished);
  CHECK(part.step == 3);
  CHECK(fs::exists(fs::path(opt.out_dir) / "checkpoint" / "state.json"));
  CHECK_FALSE(fs::exists(fs::path(opt.out_dir) / "model.json"));
  opt.stop_at_step = 0;
  opt.resume = true;
  const auto rest = train_encoder(tiny_config(), vq, ds, opt);
  REQUIRE(rest.finished);
  CHECK(rest.step == 6);
  CHECK(rest.loss.size() == 3);
  CHECK(rest.loss.back() == full.loss.back());
  const auto wa = weights(*full.model->encoder), wb = weights(*rest.model->encoder);
  REQUIRE(wa.size() == wb.size());
  for (size_t i = 0; i < wa.size(); ++i) CHECK(torch::equal(wa[i], wb[i]));
  // The validation from before the stop (step 3) is in the resumed run's history and its model.json.
  REQUIRE(part.history.size() == 1);
  REQUIRE(rest.history.size() == full.history.size());
  for (size_t i = 0; i < full.history.size(); ++i) {
    CHECK(rest.history[i]["step"] == full.history[i]["step"]);
    CHECK(rest.history[i]["mpjpe_mm"] == full.history[i]["mpjpe_mm"]);
  }
  {
    std::ifstream f(fs::path(opt.out_dir) / "model.json");
    const auto info = nlohmann::json::parse(f);
    CHECK(info.at("training").at("validation").size() == full.history.size());
  }
  // Finished and its checkpoint gone: --resume again is refused, not a silent retraining.
  CHECK_FALSE(fs::exists(fs::path(opt.out_dir) / "checkpoint"));
  CHECK_THROWS_WITH(train_encoder(tiny_config(), vq, ds, opt), Catch::Contains("holds a finished model"));

  // The schedule is applied: lr_min == lr is the constant schedule, a decay ends elsewhere.
  auto flat = tiny_config();
  flat.train.lr_min = flat.train.lr;
  auto constant = tiny_config();
  constant.train.lr_schedule = "constant";
  opt.resume = false;
  opt.out_dir = test::temp_dir("encoder_train_flat").string();
  const auto wf = weights(*train_encoder(flat, vq, ds, opt).model->encoder);
  opt.out_dir = test::temp_dir("encoder_train_constant").string();
  const auto wc = weights(*train_encoder(constant, vq, ds, opt).model->encoder);
  for (size_t i = 0; i < wf.size(); ++i) CHECK(torch::equal(wf[i], wc[i]));
  bool differs = false;
  for (size_t i = 0; i < wa.size(); ++i) differs = differs || !torch::equal(wa[i], wc[i]);
  CHECK(differs);

  // A checkpoint of another architecture is refused.
  opt.resume = true;
  opt.stop_at_step = 2;
  opt.out_dir = test::temp_dir("encoder_train_arch").string();
  train_encoder(tiny_config(), vq, ds, opt);
  auto other = tiny_config();
  other.d_model = 64;
  opt.stop_at_step = 0;
  CHECK_THROWS_WITH(train_encoder(other, vq, ds, opt), Catch::Contains("architecture"));
  // ... and so is one with another recipe, naming the field; without --resume the checkpoint is kept.
  auto slower = tiny_config();
  slower.train.lr /= 2;
  CHECK_THROWS_WITH(train_encoder(slower, vq, ds, opt), Catch::Contains("another recipe (recipe.lr: "));
  opt.resume = false;
  CHECK_THROWS_WITH(train_encoder(tiny_config(), vq, ds, opt), Catch::Contains("holds an unfinished run (step 2)"));
  // The code temperature is inference only: the run resumes under another one, and the model carries it.
  auto hotter = tiny_config();
  hotter.code_temperature = 1.25;
  opt.resume = true;
  const auto resumed = train_encoder(hotter, vq, ds, opt);
  REQUIRE(resumed.finished);
  CHECK(resumed.model->code_temperature == 1.25);
}

TEST_CASE("a weight-averaged run resumes exactly and ships the average", "[train]") {
  const auto ds = test::synthetic_dataset(8, 4, 16);
  const auto vq = test::tiny_vqvae(test::features_of(ds.train));
  auto cfg = tiny_config();
  cfg.train.weight_ema = 0.5;
  cfg.train.weight_ema_start = 2;
  CaptureTrainOptions opt;
  opt.console = false;
  opt.out_dir = test::temp_dir("encoder_train_ema_full").string();
  const auto full = train_encoder(cfg, vq, ds, opt);
  REQUIRE(full.finished);
  CHECK(full.ema_updates == 5);  // steps 2..6
  const auto m = load_capture_model(opt.out_dir);
  const auto& training = m->info["training"];
  CHECK(training["weight_ema"]["updates"] == 5);
  CHECK(training["validation"].back().contains("weight_ema"));
  CHECK(training["final"] == training["validation"].back()["weight_ema"]);

  // Keeping the average leaves training alone: the same run without it ends with the weights (and the final
  // validation) of the trained model, and the shipped average differs from them.
  opt.out_dir = test::temp_dir("encoder_train_ema_off").string();
  const auto plain = train_encoder(tiny_config(), vq, ds, opt);
  CHECK(plain.loss == full.loss);
  CHECK(plain.history.back()["mpjpe_mm"] == full.history.back()["mpjpe_mm"]);
  const auto wp = weights(*plain.model->encoder), wm = weights(*m->encoder);
  bool differs = false;
  for (size_t i = 0; i < wp.size(); ++i) differs = differs || !torch::equal(wp[i], wm[i]);
  CHECK(differs);

  // Stopped after the average began and resumed: the same average.
  opt.out_dir = test::temp_dir("encoder_train_ema_resumed").string();
  opt.stop_at_step = 4;
  REQUIRE_FALSE(train_encoder(cfg, vq, ds, opt).finished);
  CHECK(fs::exists(fs::path(opt.out_dir) / "checkpoint" / "ema.pt"));
  opt.stop_at_step = 0;
  opt.resume = true;
  const auto rest = train_encoder(cfg, vq, ds, opt);
  REQUIRE(rest.finished);
  CHECK(rest.ema_updates == 5);
  const auto wf = weights(*full.model->encoder), wr = weights(*rest.model->encoder);
  for (size_t i = 0; i < wf.size(); ++i) CHECK(torch::equal(wf[i], wr[i]));
}

TEST_CASE("the paper's loss (CE + lambda x joint error in mm) trains too", "[train]") {
  const auto ds = test::synthetic_dataset(8, 0, 16, /*noisy=*/false);
  const auto vq = test::tiny_vqvae(test::features_of(ds.train));
  auto cfg = tiny_config();
  cfg.loss = EncoderLoss::kPaper;
  cfg.lambda = 0.001;
  cfg.train.steps = 2;
  cfg.train.setups = "H,LW+RW";
  CaptureTrainOptions opt;
  opt.console = false;
  opt.out_dir = test::temp_dir("encoder_train_paper").string();
  const auto res = train_encoder(cfg, vq, ds, opt);
  CHECK(res.finished);
  CHECK(res.val.windows == 0);  // no val split
  CHECK(std::isfinite(res.loss.back()));
  std::ifstream log((fs::path(opt.out_dir) / "train.log").string());
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  CHECK(text.find("joint_mm") != std::string::npos);
  CHECK(text.find("2 setups") != std::string::npos);

  // The root-relative joint term (joint_loss_weight) adds to the loss and is logged.
  cfg.loss = EncoderLoss::kCode;
  cfg.lambda = 1.0;
  opt.out_dir = test::temp_dir("encoder_train_joint_a").string();
  const auto without = train_encoder(cfg, vq, ds, opt);
  cfg.joint_loss_weight = 40.0;
  opt.out_dir = test::temp_dir("encoder_train_joint_b").string();
  const auto with = train_encoder(cfg, vq, ds, opt);
  CHECK(with.loss.front() > without.loss.front());  // same first batch, one more non-negative term
  CHECK(with.model->info["training"]["joint_loss_weight"] == 40.0);
  std::ifstream log_b((fs::path(opt.out_dir) / "train.log").string());
  const std::string text_b((std::istreambuf_iterator<char>(log_b)), std::istreambuf_iterator<char>());
  CHECK(text_b.find(" joint ") != std::string::npos);
}

TEST_CASE("extra training datasets of another window length join as pools, resume exactly and never leak", "[train]") {
  const auto ds = test::synthetic_dataset(8, 4, 16);
  const auto extra = test::synthetic_extra_dataset(12, 8);
  const auto vq = test::tiny_vqvae(test::features_of(ds.train));
  auto cfg = tiny_config();
  cfg.train.steps = 12;

  CaptureTrainOptions opt;
  opt.console = false;
  opt.extra_train = {&extra};
  opt.out_dir = test::temp_dir("encoder_train_pools").string();
  const auto full = train_encoder(cfg, vq, ds, opt);
  REQUIRE(full.finished);
  REQUIRE(full.pool_steps.size() == 2);
  CHECK(full.pool_steps[0] + full.pool_steps[1] == 12);
  CHECK(full.pool_steps[0] > 0);  // 128 of 224 frames: the main pool gets ~57 % of the steps
  CHECK(full.pool_steps[1] > 0);
  const auto& extra_info = full.model->info["training"]["extra_train"];
  REQUIRE(extra_info.size() == 1);
  CHECK(extra_info[0]["train_windows"] == 12);
  CHECK(extra_info[0]["frames"] == 8);

  // Both pools' samplers are in the checkpoint: stopped and resumed gives the uninterrupted weights.
  opt.out_dir = test::temp_dir("encoder_train_pools_resumed").string();
  opt.stop_at_step = 5;
  REQUIRE_FALSE(train_encoder(cfg, vq, ds, opt).finished);
  opt.stop_at_step = 0;
  opt.resume = true;
  const auto rest = train_encoder(cfg, vq, ds, opt);
  REQUIRE(rest.finished);
  CHECK(rest.pool_steps[0] + rest.pool_steps[1] == 7);
  const auto wa = weights(*full.model->encoder), wb = weights(*rest.model->encoder);
  REQUIRE(wa.size() == wb.size());
  for (size_t i = 0; i < wa.size(); ++i) CHECK(torch::equal(wa[i], wb[i]));

  // A subject the main dataset validates on must not be trained on through an extra dataset.
  opt.resume = false;
  opt.out_dir = test::temp_dir("encoder_train_pools_leak").string();
  auto leaky = extra;
  leaky.train.subject[3] = "synthetic";  // the main dataset's val subject
  opt.extra_train = {&leaky};
  CHECK_THROWS_WITH(train_encoder(cfg, vq, ds, opt), Catch::Contains("subject 'synthetic'"));
  const auto clean_only = test::synthetic_extra_dataset(12, 8, /*noisy=*/false);
  opt.extra_train = {&clean_only};
  CHECK_THROWS_WITH(train_encoder(cfg, vq, ds, opt), Catch::Contains("without noisy IMUs"));
}
