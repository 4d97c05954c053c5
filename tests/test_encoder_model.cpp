// The multi-modal encoder module, its configuration, Gumbel straight-through and code -> latent selection.
// libtorch first: its glog defines CHECK, and Catch's CHECK must be the one that stays defined.
#include <torch/torch.h>
#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>

#include "pipeline/capture/capture_config.h"
#include "pipeline/capture/encoder.h"
#include "pipeline/capture/inputs.h"
#include "pipeline/core/config.h"
#include "test_encoder_support.h"

using namespace ego4o;
using namespace ego4o::capture;

namespace {

EncoderConfig tiny_encoder_config() {
  EncoderConfig c;
  c.name = "tiny";
  c.d_model = 32;
  c.heads = 4;
  c.layers1 = 1;
  c.ffn1 = 64;
  c.width2 = 32;
  c.heads2 = 4;
  c.layers2 = 1;
  c.ffn2 = 64;
  c.dropout = 0.0;
  c.max_token_steps = 8;
  return c;
}

}  // namespace

TEST_CASE("encoder logits are [B, 6, S, K] and the inputs must fit", "[encoder]") {
  torch::manual_seed(1);
  MultiModalEncoder enc(tiny_encoder_config(), 16);
  enc->eval();
  const auto tok = torch::randn({3, 5, 6, 36});
  const auto logits = enc->forward(tok);
  CHECK(logits.sizes() == at::IntArrayRef({3, 6, 5, 16}));
  CHECK_THROWS_WITH(enc->forward(torch::randn({1, 9, 6, 36})), Catch::Contains("token steps"));
  CHECK_THROWS_WITH(enc->forward(torch::randn({1, 2, 5, 36})), Catch::Contains("[B, S, 6, 36]"));
  CHECK_THROWS_WITH(enc->forward(tok, torch::zeros({3, 7})), Catch::Contains("text"));
  // The text and image tokens are in the sequence: a text feature changes the logits.
  const auto with_text = enc->forward(tok, torch::ones({3, 512}));
  CHECK((with_text - logits).abs().max().item<float>() > 1e-4f);
  const auto with_zero_image = enc->forward(tok, {}, torch::zeros({3, 512}));
  CHECK(torch::allclose(with_zero_image, logits));
}

TEST_CASE("the slot embedding is optional and learned", "[encoder]") {
  auto c = tiny_encoder_config();
  MultiModalEncoder off(c, 16);
  c.slot_embedding = true;
  MultiModalEncoder on(c, 16);
  CHECK(on->parameter_count() == off->parameter_count() + 6 * 32);
  CHECK(on->named_parameters().contains("slot_embed.weight"));
}

TEST_CASE("sinusoidal positions: sin on even, cos on odd channels", "[encoder]") {
  const auto pe = sinusoidal_table(10, 8);
  CHECK(pe[0][0].item<float>() == 0.f);
  CHECK(pe[0][1].item<float>() == 1.f);
  CHECK(pe[3][0].item<float>() == Approx(std::sin(3.0)));
  CHECK(pe[3][1].item<float>() == Approx(std::cos(3.0)));
  CHECK(pe[5][2].item<float>() == Approx(std::sin(5.0 / std::pow(10000.0, 2.0 / 8))).margin(1e-6));
}

TEST_CASE("hard Gumbel straight-through: one-hot forward, gradients reach the logits through the decoder",
          "[encoder]") {
  const auto ds = test::synthetic_dataset(4, 0, 16);
  auto vq = test::tiny_vqvae(test::features_of(ds.train));
  for (auto& p : vq.model->parameters()) p.set_requires_grad(false);
  torch::manual_seed(3);
  auto logits = torch::randn({2, 6, 4, 16}).requires_grad_(true);
  const auto w = gumbel_softmax_hard(logits, 1.0);
  // Forward: exactly one 1 per distribution (up to the straight-through rounding).
  CHECK(w.sum(-1).sub(1).abs().max().item<float>() < 1e-5f);
  CHECK(std::get<0>(w.max(-1)).sub(1).abs().max().item<float>() < 1e-5f);
  const auto idx = w.argmax(-1);
  const auto lat = codes_to_latents(w, *vq.model);
  REQUIRE(lat.sizes() == at::IntArrayRef({2, 6 * 8, 4}));
  CHECK((lat - vq.model->dequantize(idx)).abs().max().item<float>() < 1e-5f);
  const auto decoded = vq.model->decode_latents(lat);
  REQUIRE(decoded.sizes() == at::IntArrayRef({2, 16, 263}));
  decoded.pow(2).mean().backward();
  REQUIRE(logits.grad().defined());
  CHECK(torch::isfinite(logits.grad()).all().item<bool>());
  CHECK(logits.grad().abs().sum().item<float>() > 0.f);
  // Every part's logits get a gradient (each part's codebook feeds the shared decoder).
  for (int p = 0; p < 6; ++p) CHECK(logits.grad().select(1, p).abs().sum().item<float>() > 0.f);
  // With plain argmax codes nothing would flow: the straight-through term is what carries it.
  const auto hard = torch::one_hot(idx, 16).to(torch::kFloat);
  CHECK_FALSE(hard.requires_grad());
}

TEST_CASE("one-hot code weights select the codebook vectors as the VQ-VAE's dequantize", "[encoder]") {
  const auto ds = test::synthetic_dataset(4, 0, 16);
  auto vq = test::tiny_vqvae(test::features_of(ds.train));
  const auto codes = vq.model->encode(test::features_of(ds.train));
  const auto oh = torch::one_hot(codes, 16).to(torch::kFloat);
  CHECK(torch::allclose(codes_to_latents(oh, *vq.model), vq.model->dequantize(codes), 1e-5, 1e-6));
  CHECK(argmax_codes(oh).equal(codes));
  CHECK_THROWS(codes_to_latents(torch::zeros({1, 5, 4, 16}), *vq.model));
}

TEST_CASE("a tiny encoder overfits one batch within seconds", "[encoder]") {
  const auto ds = test::synthetic_dataset(4, 0, 16);
  const auto feats = test::features_of(ds.train);
  auto vq = test::tiny_vqvae(feats);
  for (auto& p : vq.model->parameters()) p.set_requires_grad(false);
  const auto codes = vq.model->encode(feats);
  const auto imu = torch::from_blob(const_cast<float*>(ds.train.imu.data()), {4, 16, 5, 12}, torch::kFloat);
  const auto tokens = build_imu_tokens(imu, std::vector<core::ImuMask>{0x3, 0x1f, 0x10, 0x6});
  torch::manual_seed(7);
  MultiModalEncoder enc(tiny_encoder_config(), 16);
  enc->train();
  torch::optim::Adam adam(enc->parameters(), torch::optim::AdamOptions(3e-3));
  const auto t0 = std::chrono::steady_clock::now();
  double first = 0, last = 0;
  for (int i = 0; i < 300; ++i) {
    const auto logits = enc->forward(tokens);
    auto ce = torch::nn::functional::cross_entropy(logits.reshape({-1, 16}), codes.reshape({-1}));
    // The reconstruction term through the Gumbel path also runs (lambda 1, as the code).
    const auto rec =
        torch::mse_loss(vq.model->decode_latents(codes_to_latents(gumbel_softmax_hard(logits, 1.0), *vq.model)), feats);
    if (i == 0) first = ce.item<double>();
    last = ce.item<double>();
    adam.zero_grad();
    (ce + 0.1 * rec).backward();
    adam.step();
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  INFO("CE " << first << " -> " << last << " in " << s << " s");
  CHECK(first > 1.5);          // ~ln 16 at the start
  CHECK(last < first / 20.0);  // memorised
  CHECK(s < 30.0);
  enc->eval();
  const auto acc = (enc->forward(tokens).argmax(-1) == codes).to(torch::kFloat).mean().item<double>();
  CHECK(acc > 0.95);
}

TEST_CASE("encoder configs: presets load, unknown keys and bad values are rejected, YAML round trips", "[config]") {
  const std::string root = EGO4O_SOURCE_DIR;
  const auto paper = load_encoder_config(root + "/configs/model/encoder-paper.yaml");
  CHECK(paper.d_model == 512);
  CHECK(paper.layers1 == 4);
  CHECK(paper.ffn1 == 2048);
  CHECK(paper.width2 == 256);
  CHECK(paper.layers2 == 3);
  CHECK(paper.ffn2 == 1024);
  CHECK(paper.heads == 4);
  CHECK(paper.dropout == Approx(0.1));
  CHECK(paper.train.lr == Approx(1e-4));
  CHECK(paper.train.batch == 128);
  CHECK(paper.loss == EncoderLoss::kCode);
  const auto cpu = load_encoder_config(root + "/configs/model/encoder-cpu.yaml");
  CHECK(cpu.d_model < 512);
  // The measured wide variant differs from the cpu preset in its widths only (docs/RESULTS.md "Capacity").
  auto wide = load_encoder_config(root + "/configs/model/encoder-cpu-wide.yaml");
  CHECK(wide.d_model == 2 * cpu.d_model);
  CHECK(wide.width2 == 2 * cpu.width2);
  CHECK(wide.ffn1 == 2 * cpu.ffn1);
  CHECK(wide.ffn2 == 2 * cpu.ffn2);
  wide.name = cpu.name;
  wide.d_model = cpu.d_model;
  wide.width2 = cpu.width2;
  wide.ffn1 = cpu.ffn1;
  wide.ffn2 = cpu.ffn2;
  // The code temperature is calibrated per model (docs/RESULTS.md "Code temperature"); the wide one's is not.
  CHECK(cpu.code_temperature == 1.25);
  CHECK(wide.code_temperature == 1.0);
  wide.code_temperature = cpu.code_temperature;
  CHECK(encoder_config_to_yaml(wide) == encoder_config_to_yaml(cpu));
  const auto base = load_baseline_config(root + "/configs/model/baseline-cpu.yaml");
  CHECK(base.hidden > 0);
  CHECK(base.train.batch == cpu.train.batch);  // the same budget as the encoder preset
  CHECK(base.train.steps == cpu.train.steps);
  CHECK(base.train.weight_ema == cpu.train.weight_ema);  // and the same weight average
  CHECK(base.train.weight_ema_start == cpu.train.weight_ema_start);
  CHECK(cpu.train.weight_ema > 0);

  CHECK_THROWS_WITH(parse_encoder_config("d_model: 64\nheads: 4\nlayers: 3\n", "x.yaml"), Catch::Contains("layers"));
  CHECK_THROWS_WITH(parse_encoder_config("d_model: 30\nheads: 4\n", "x.yaml"), Catch::Contains("heads"));
  CHECK_THROWS_WITH(parse_encoder_config("loss: joint\n", "x.yaml"), Catch::Contains("loss"));
  CHECK_THROWS_WITH(parse_encoder_config("recon_latents: soft\n", "x.yaml"), Catch::Contains("recon_latents"));
  CHECK_THROWS_WITH(parse_encoder_config("joint_loss_weight: -1\n", "x.yaml"), Catch::Contains("joint_loss_weight"));
  CHECK_THROWS_WITH(parse_encoder_config("code_temperature: 0\n", "x.yaml"), Catch::Contains("code_temperature"));
  CHECK_THROWS_WITH(parse_encoder_config("code_temperature: 101\n", "x.yaml"), Catch::Contains("[0.01, 100]"));
  CHECK(parse_encoder_config("name: old\n", "x.yaml").code_temperature == 1.0);  // configs from before the key
  CHECK_THROWS_WITH(parse_encoder_config("train:\n  setups: H,XX\n", "x.yaml"), Catch::Contains("train.setups"));
  CHECK_THROWS_WITH(parse_encoder_config("train:\n  lrate: 1\n", "x.yaml"), Catch::Contains("lrate"));
  CHECK_THROWS_WITH(parse_baseline_config("hidden: 0\n", "b.yaml"), Catch::Contains("hidden"));
  CHECK_THROWS_WITH(parse_encoder_config("train:\n  lr_schedule: step\n", "x.yaml"),
                    Catch::Contains("train.lr_schedule"));
  CHECK_THROWS_WITH(parse_baseline_config("train:\n  lr: 1e-3\n  lr_min: 1e-2\n", "b.yaml"),
                    Catch::Contains("train.lr_min"));
  CHECK_THROWS_WITH(parse_encoder_config("train:\n  weight_ema: 1\n", "x.yaml"), Catch::Contains("train.weight_ema"));
  CHECK_THROWS_WITH(parse_baseline_config("train:\n  weight_ema_start: -5\n", "b.yaml"),
                    Catch::Contains("train.weight_ema_start"));

  auto c = cpu;
  c.slot_embedding = true;
  c.loss = EncoderLoss::kPaper;
  c.lambda = 0.001;
  c.recon_latents = "expected";
  c.joint_loss_weight = 40.0;
  c.code_temperature = 1.5;
  c.train.setups = "H,LW+RW";
  c.train.lr_schedule = "cosine";
  c.train.lr_min = 1e-5;
  c.train.weight_ema = 0.999;
  c.train.weight_ema_start = 3200;
  const auto back = parse_encoder_config(encoder_config_to_yaml(c));
  CHECK(encoder_config_to_yaml(back) == encoder_config_to_yaml(c));
  CHECK(back.loss == EncoderLoss::kPaper);
  CHECK(back.recon_latents == "expected");
  CHECK(back.joint_loss_weight == 40.0);
  CHECK(back.code_temperature == 1.5);
  CHECK(back.train.lr_schedule == "cosine");
  CHECK(back.train.lr_min == 1e-5);
  CHECK(back.train.weight_ema == 0.999);
  CHECK(back.train.weight_ema_start == 3200);
  auto b = base;
  b.joint_loss_weight = 0.25;
  CHECK(baseline_config_to_yaml(parse_baseline_config(baseline_config_to_yaml(b))) == baseline_config_to_yaml(b));
}
