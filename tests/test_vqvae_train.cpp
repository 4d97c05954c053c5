// VQ-VAE training: a tiny model overfits one batch, model directories round-trip, resume is exact.
// libtorch first: its glog defines CHECK, and Catch's CHECK must be the one that stays defined.
#include <torch/torch.h>
// clang-format off
#include <catch2/catch.hpp>
// clang-format on

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>

#include "pipeline/core/npy.h"
#include "pipeline/model/vqvae.h"
#include "pipeline/model/vqvae_config.h"
#include "pipeline/model/vqvae_io.h"
#include "pipeline/model/vqvae_modules.h"
#include "pipeline/model/vqvae_train.h"
#include "test_support.h"

using namespace ego4o;
using namespace ego4o::model;
namespace fs = std::filesystem;

namespace {

// Smooth synthetic "normalised features": per window and channel a sinusoid of random frequency and phase.
at::Tensor synthetic(int64_t windows, int64_t frames, uint64_t seed) {
  auto gen = at::detail::createCPUGenerator(seed);
  const auto f = torch::rand({windows, 1, 263}, gen) * 2.0 + 0.5;
  const auto phase = torch::rand({windows, 1, 263}, gen) * 6.283;
  const auto t = torch::arange(frames, torch::kFloat).view({1, frames, 1}) / frames;
  return torch::sin(6.283 * f * t + phase);
}

VqvaeConfig tiny_config() {
  VqvaeConfig c;
  c.name = "tiny";
  c.width = 32;
  c.code_dim = 8;
  c.codebook_size = 32;
  c.train.lr = 2e-3;
  c.train.batch = 4;
  c.train.steps = 200;
  c.train.checkpoint_every = 0;
  c.train.log_every = 100;
  c.train.val_every = 100000;
  c.train.threads = 1;  // tiny models: a second thread only adds synchronisation on a busy machine
  return c;
}

const at::Tensor kMean = torch::zeros({263});
const at::Tensor kStd = torch::full({263}, 0.05f);

bool same_state(torch::nn::Module& a, torch::nn::Module& b) {
  const auto pa = a.named_parameters(), pb = b.named_parameters();
  const auto ba = a.named_buffers(), bb = b.named_buffers();
  if (pa.size() != pb.size() || ba.size() != bb.size()) return false;
  for (const auto& kv : pa)
    if (!torch::equal(kv.value(), pb[kv.key()])) return false;
  for (const auto& kv : ba)
    if (!torch::equal(kv.value(), bb[kv.key()])) return false;
  return true;
}

}  // namespace

TEST_CASE("a tiny VQ-VAE overfits one batch", "[vqvae][train]") {
  torch::set_num_threads(1);
  const auto dir = test::temp_dir("vqvae_overfit");
  const auto x = synthetic(4, 16, 1);
  VqvaeTrainOptions opt;
  opt.out_dir = dir.string();
  opt.console = false;
  opt.dataset_manifest_sha256 = "abc123";
  const auto res = train_vqvae(tiny_config(), x, x, kMean, kStd, opt);
  REQUIRE(res.finished);
  REQUIRE(res.loss.size() == 200u);
  const double first = res.loss.front();
  double last = 0;
  for (size_t i = res.loss.size() - 10; i < res.loss.size(); ++i) last += res.loss[i] / 10;
  INFO("first loss " << first << ", mean of the last 10 " << last);
  CHECK(last < first / 10);
  CHECK(res.val.windows == 4);
  CHECK(std::isfinite(res.val.mpjpe_mm));

  // The directory is complete and self-describing.
  for (const char* f :
       {kVqvaeConfigFile, kVqvaeWeightsFile, kVqvaeMeanFile, kVqvaeStdFile, kVqvaeInfoFile, "train.log"}) {
    CHECK(fs::exists(dir / f));
  }
  CHECK_FALSE(fs::exists(dir / "checkpoint"));
  std::ifstream log(dir / "train.log");
  std::stringstream ss;
  ss << log.rdbuf();
  CHECK_THAT(ss.str(), Catch::Contains("step 100/200") && Catch::Contains("steps/s") && Catch::Contains("eta") &&
                           Catch::Contains("usage") && Catch::Contains("ppl") && Catch::Contains("mpjpe"));

  // Load in one call: identical outputs, metadata from model.json.
  const auto loaded = load_vqvae(dir.string());
  CHECK(loaded.info["kind"] == "vqvae-part");
  CHECK(loaded.info["parameters"] == res.model->parameter_count());
  CHECK(loaded.info["training"]["dataset_manifest_sha256"] == "abc123");
  CHECK(loaded.info["training"]["steps"] == 200);
  CHECK(loaded.info["training"]["final"].contains("val_mpjpe_mm"));
  CHECK(loaded.config.width == 32);
  CHECK(torch::equal(loaded.std, kStd));
  CHECK(same_state(*loaded.model, *res.model));
  const auto a = reconstruct(*res.model, x, 3);
  const auto b = reconstruct(*loaded.model, x, 3);
  CHECK(torch::equal(a, b));
  CHECK(torch::equal(res.model->encode(x), loaded.model->encode(x)));
}

TEST_CASE("regularised training: seeded, each regulariser changes the run, a denoising run still learns",
          "[vqvae][train]") {
  torch::set_num_threads(1);
  const auto x = synthetic(4, 16, 2);
  const auto run = [&](double dropout, double noise, const std::string& name) {
    auto c = tiny_config();
    c.train.steps = 100;
    c.train.dropout = dropout;
    c.train.feature_noise_std = noise;
    VqvaeTrainOptions opt;
    opt.out_dir = test::temp_dir(name).string();
    opt.console = false;
    return train_vqvae(c, x, x, kMean, kStd, opt).loss;
  };
  const auto plain = run(0, 0, "vqvae_reg_plain");
  const auto noisy = run(0, 0.5, "vqvae_reg_noise");
  const auto dropped = run(0.3, 0, "vqvae_reg_drop");
  REQUIRE(plain.size() == 100u);
  // The first step's codebook comes from the (noisy) encodings, so the losses part from step one.
  CHECK(noisy.front() != plain.front());
  CHECK(dropped.front() != plain.front());
  CHECK(run(0, 0.5, "vqvae_reg_noise2") == noisy);  // same seed, same noise draws
  CHECK(run(0.3, 0, "vqvae_reg_drop2") == dropped);
  // Scored against clean targets, a denoising run still learns.
  INFO("noisy run: first loss " << noisy.front() << ", last " << noisy.back());
  CHECK(noisy.back() < noisy.front() / 2);
}

TEST_CASE("model directories round-trip for both kinds; bad directories are named", "[vqvae][io]") {
  torch::set_num_threads(1);
  for (auto mode : {VqvaeMode::kPart, VqvaeMode::kHolistic}) {
    auto cfg = tiny_config();
    cfg.mode = mode;
    if (mode == VqvaeMode::kHolistic) cfg.code_dim = 48;
    torch::manual_seed(11);
    auto m = make_vqvae(cfg);
    m->train();
    const auto x = synthetic(6, 16, 2);
    m->forward(x);  // initialises the codebooks
    const auto dir = test::temp_dir("vqvae_io");
    save_vqvae(dir.string(), *m, kMean, kStd, {{"note", "test"}});
    const auto l = load_vqvae(dir.string());
    CHECK(l.info["kind"] == m->kind());
    CHECK(l.info["training"]["note"] == "test");
    CHECK(same_state(*l.model, *m));
    m->eval();
    CHECK(torch::equal(reconstruct(*m, x), reconstruct(*l.model, x)));
    // Batched reconstruction equals one eval forward.
    torch::NoGradGuard ng;
    CHECK(torch::allclose(reconstruct(*m, x, 4), m->forward(x).recon, 1e-5, 1e-6));
  }
  const auto dir = test::temp_dir("vqvae_io_bad");
  CHECK_THROWS_WITH(load_vqvae(dir.string()), Catch::Contains("model.json"));
  auto cfg = tiny_config();
  auto m = make_vqvae(cfg);
  save_vqvae(dir.string(), *m, kMean, kStd);
  auto other = cfg;
  other.width = 16;
  save_vqvae_config(other, (dir / kVqvaeConfigFile).string());
  CHECK_THROWS_WITH(load_vqvae(dir.string()), Catch::Contains("weights.pt"));
  // Statistics that would make every pose NaN are refused, naming the file and the value.
  save_vqvae(dir.string(), *m, kMean, kStd);
  std::vector<float> mean(263, 0.0f);
  mean[7] = std::numeric_limits<float>::quiet_NaN();
  core::write_npy_f32((dir / kVqvaeMeanFile).string(), {263}, mean);
  CHECK_THROWS_WITH(load_vqvae(dir.string()), Catch::Contains("mean.npy") && Catch::Contains("value 7"));
  save_vqvae(dir.string(), *m, kMean, kStd);
  auto stdv = std::vector<float>(263, 1.0f);
  stdv[3] = std::numeric_limits<float>::infinity();
  core::write_npy_f32((dir / kVqvaeStdFile).string(), {263}, stdv);
  CHECK_THROWS_WITH(load_vqvae(dir.string()), Catch::Contains("std.npy") && Catch::Contains("value 3"));
  stdv[3] = 0.0f;
  core::write_npy_f32((dir / kVqvaeStdFile).string(), {263}, stdv);
  CHECK_THROWS_WITH(load_vqvae(dir.string()), Catch::Contains("std.npy") && Catch::Contains("> 0"));
  std::ofstream(dir / "model.json") << "[1, 2]";
  CHECK_THROWS_WITH(load_vqvae(dir.string()), Catch::Contains("model.json"));
  // One NaN weight would load and make every pose NaN: refused, naming the file and the tensor.
  {
    torch::NoGradGuard ng;
    auto p = m->named_parameters().values().back();
    p.view({-1})[p.numel() - 1] = std::numeric_limits<float>::quiet_NaN();
  }
  save_vqvae(dir.string(), *m, kMean, kStd);
  CHECK_THROWS_WITH(load_vqvae(dir.string()), Catch::Contains("weights.pt") && Catch::Contains("non-finite"));
  std::ofstream(dir / kVqvaeWeightsFile, std::ios::trunc) << "PK\x03\x04 not a zip archive";
  CHECK_THROWS_WITH(load_vqvae(dir.string()), Catch::Contains("weights.pt"));
}

TEST_CASE("resume continues at the same step with the uninterrupted run's results", "[vqvae][train]") {
  torch::set_num_threads(1);
  auto cfg = tiny_config();
  cfg.codebook_size = 40;  // more codes than a batch's 16 encodings: dead-code reset draws torch noise
  cfg.train.steps = 12;
  cfg.train.batch = 4;
  cfg.train.checkpoint_every = 5;
  cfg.train.log_every = 4;
  cfg.train.val_every = 3;
  cfg.train.joint_loss_weight = 0.5;
  cfg.train.lr_schedule = "cosine";         // a function of the step: the resumed run continues the same curve
  const auto train = synthetic(10, 16, 3);  // 2 steps per epoch: reshuffles are crossed
  const auto val = synthetic(3, 16, 4);
  VqvaeTrainOptions opt;
  opt.console = false;

  opt.out_dir = test::temp_dir("vqvae_resume_a").string();
  const auto a = train_vqvae(cfg, train, val, kMean, kStd, opt);
  REQUIRE(a.finished);

  opt.out_dir = test::temp_dir("vqvae_resume_b").string();
  opt.stop_at_step = 7;
  const auto b1 = train_vqvae(cfg, train, val, kMean, kStd, opt);
  CHECK_FALSE(b1.finished);
  CHECK(b1.step == 7);
  CHECK(fs::exists(fs::path(opt.out_dir) / "checkpoint" / "state.json"));
  CHECK_FALSE(fs::exists(fs::path(opt.out_dir) / kVqvaeInfoFile));
  // Without --resume the unfinished run is not replaced.
  CHECK_THROWS_WITH(train_vqvae(cfg, train, val, kMean, kStd, opt),
                    Catch::Contains("holds an unfinished run (step 7)") && Catch::Contains("--resume"));
  // Another recipe cannot resume it: the refusal names the field.
  auto faster = cfg;
  faster.train.lr *= 2;
  opt.resume = true;
  CHECK_THROWS_WITH(train_vqvae(faster, train, val, kMean, kStd, opt), Catch::Contains("another recipe (recipe.lr: "));
  // Killed between the two renames of a checkpoint swap: checkpoint.old alone is the checkpoint.
  fs::rename(fs::path(opt.out_dir) / "checkpoint", fs::path(opt.out_dir) / "checkpoint.old");
  opt.stop_at_step = 0;
  const auto b2 = train_vqvae(cfg, train, val, kMean, kStd, opt);
  REQUIRE(b2.finished);
  CHECK_FALSE(fs::exists(fs::path(opt.out_dir) / "checkpoint.old"));
  CHECK(b2.step == 12);
  REQUIRE(b2.loss.size() == 5u);
  for (size_t i = 0; i < 5; ++i) CHECK(b2.loss[i] == a.loss[7 + i]);
  for (size_t i = 0; i < 7; ++i) CHECK(b1.loss[i] == a.loss[i]);
  CHECK(same_state(*a.model, *b2.model));
  CHECK(b2.val.mpjpe_mm == a.val.mpjpe_mm);
  // Finished: --resume again would retrain from scratch and overwrite it, so it is refused.
  CHECK_THROWS_WITH(train_vqvae(cfg, train, val, kMean, kStd, opt), Catch::Contains("holds a finished model"));

  // A stop request (ego4o train's SIGINT/SIGTERM handler sets it) checkpoints and returns unfinished after
  // the current step; the resumed run ends as the uninterrupted one.
  std::atomic<bool> stop{true};
  opt.out_dir = test::temp_dir("vqvae_resume_d").string();
  opt.resume = false;
  opt.stop_requested = &stop;
  const auto d1 = train_vqvae(cfg, train, val, kMean, kStd, opt);
  CHECK_FALSE(d1.finished);
  CHECK(d1.step == 0);
  CHECK(fs::exists(fs::path(opt.out_dir) / "checkpoint" / "state.json"));
  stop = false;
  opt.resume = true;
  const auto d2 = train_vqvae(cfg, train, val, kMean, kStd, opt);
  REQUIRE(d2.finished);
  CHECK(same_state(*a.model, *d2.model));
  opt.stop_requested = nullptr;

  // Another architecture cannot resume this checkpoint.
  opt.out_dir = test::temp_dir("vqvae_resume_c").string();
  opt.resume = false;
  opt.stop_at_step = 2;
  train_vqvae(cfg, train, val, kMean, kStd, opt);
  auto other = cfg;
  other.width = 16;
  opt.resume = true;
  opt.stop_at_step = 0;
  CHECK_THROWS_WITH(train_vqvae(other, train, val, kMean, kStd, opt), Catch::Contains("architecture"));
}

TEST_CASE("a diverging run stops at the first non-finite loss and writes no model", "[vqvae][train]") {
  torch::set_num_threads(1);
  auto cfg = tiny_config();
  cfg.train.steps = 6;
  cfg.train.batch = 4;
  cfg.train.checkpoint_every = 2;
  auto train = synthetic(4, 16, 3);
  train[2][5][7].fill_(std::numeric_limits<float>::quiet_NaN());  // every batch holds it: the first loss is NaN
  VqvaeTrainOptions opt;
  opt.console = false;
  opt.out_dir = test::temp_dir("vqvae_diverge").string();
  CHECK_THROWS_WITH(train_vqvae(cfg, train, synthetic(2, 16, 4), kMean, kStd, opt),
                    Catch::Contains("training diverged: loss nan at step 1"));
  CHECK_FALSE(fs::exists(fs::path(opt.out_dir) / kVqvaeInfoFile));
  CHECK_FALSE(fs::exists(fs::path(opt.out_dir) / "checkpoint"));
}

TEST_CASE("normalisation helpers and input checks", "[vqvae][io]") {
  const auto mean = torch::randn({263});
  const auto std = torch::rand({263}) + 0.5;
  const auto raw = torch::randn({2, 8, 263});
  CHECK(torch::allclose(denormalise_features(normalise_features(raw, mean, std), mean, std), raw, 1e-5, 1e-5));
  std::vector<float> flat(2 * 8 * 263);
  for (size_t i = 0; i < flat.size(); ++i) flat[i] = static_cast<float>(i);
  const auto t = features_tensor(flat, 2, 8);
  CHECK(t[1][7][262].item<float>() == static_cast<float>(flat.size() - 1));
  CHECK_THROWS_AS(features_tensor(flat, 2, 9), std::invalid_argument);
  VqvaeTrainOptions opt;
  opt.out_dir = test::temp_dir("vqvae_bad_input").string();
  opt.console = false;
  CHECK_THROWS_AS(train_vqvae(tiny_config(), torch::randn({4, 16, 262}), {}, kMean, kStd, opt), std::invalid_argument);
}

// Not run by default: `test_vqvae_train "[.bench]"` measures the cpu preset's training speed on synthetic data.
TEST_CASE("cpu preset training speed", "[.bench]") {
  const auto cfg = load_vqvae_config(std::string(EGO4O_SOURCE_DIR) + "/configs/model/vqvae-cpu.yaml");
  for (int threads : {1, cfg.train.threads}) {
    torch::set_num_threads(threads);
    torch::manual_seed(1);
    auto m = make_vqvae(cfg);
    m->train();
    torch::optim::Adam adam(m->parameters(), torch::optim::AdamOptions(cfg.train.lr));
    const auto x = synthetic(cfg.train.batch, 148, 5);
    const int warmup = 3, steps = 15;
    std::vector<double> ms;
    for (int s = 0; s < warmup + steps; ++s) {
      const auto t0 = std::chrono::steady_clock::now();
      const auto out = m->forward(x);
      const auto loss = torch::mse_loss(out.recon, x) + cfg.commit_beta * out.commit;
      adam.zero_grad();
      loss.backward();
      adam.step();
      if (s >= warmup)
        ms.push_back(1000 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(ms.begin(), ms.end());
    double mean = 0;
    for (double v : ms) mean += v / ms.size();
    std::cout << "cpu preset: " << m->parameter_count() << " parameters, batch " << cfg.train.batch << " x 148 frames, "
              << threads << " thread(s): median " << ms[ms.size() / 2] << " ms/step (" << 1000 / ms[ms.size() / 2]
              << " steps/s), mean " << mean << " ms, min " << ms.front() << " ms\n";
  }
}

TEST_CASE("--init starts from a trained model's weights and records it; other architectures are refused",
          "[vqvae][train]") {
  torch::set_num_threads(1);
  const auto x = synthetic(4, 16, 5);
  auto cfg = tiny_config();
  cfg.train.steps = 80;
  VqvaeTrainOptions opt;
  opt.console = false;
  const auto dir_a = test::temp_dir("vqvae_init_a");
  opt.out_dir = dir_a.string();
  const auto a = train_vqvae(cfg, x, x, kMean, kStd, opt);
  REQUIRE(a.finished);

  // Continuing from A: the first loss is where A ended, far below a fresh start's (A's first).
  auto more = cfg;
  more.train.steps = 5;
  more.train.lr_schedule = "cosine";
  opt.out_dir = test::temp_dir("vqvae_init_b").string();
  const LoadedVqvae init_a = load_vqvae(dir_a.string());
  opt.init = &init_a;
  const auto b = train_vqvae(more, x, x, kMean, kStd, opt);
  REQUIRE(b.finished);
  INFO("A first " << a.loss.front() << ", A last " << a.loss.back() << ", B first " << b.loss.front());
  CHECK(b.loss.front() < a.loss.front() / 3);
  CHECK(b.loss.front() < 2 * a.loss.back());
  const auto info = load_vqvae(opt.out_dir).info;
  CHECK(info["training"]["init_from"]["dir"] == dir_a.string());
  CHECK(info["training"]["init_from"]["steps"] == 80);

  auto other = more;
  other.code_dim = 4;
  opt.out_dir = test::temp_dir("vqvae_init_c").string();
  CHECK_THROWS_WITH(train_vqvae(other, x, x, kMean, kStd, opt),
                    Catch::Contains("--init") && Catch::Contains(dir_a.string()));
}
