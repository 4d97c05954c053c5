// VQ-VAE configuration presets, YAML round trip and errors; the 6-part feature split.
#include <catch2/catch.hpp>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "pipeline/core/config.h"
#include "pipeline/model/lr_schedule.h"
#include "pipeline/model/vqvae_config.h"
#include "pipeline/model/vqvae_parts.h"
#include "test_support.h"

using namespace ego4o;
using namespace ego4o::model;

namespace {
std::string preset(const std::string& name) { return std::string(EGO4O_SOURCE_DIR) + "/configs/model/" + name; }
}  // namespace

TEST_CASE("every 263 feature index belongs to exactly one part", "[vqvae][parts]") {
  std::vector<int> seen(kFeatureDim, 0);
  for (int p = 0; p < kNumParts; ++p)
    for (int i : part_feature_indices(p)) {
      REQUIRE(i >= 0);
      REQUIRE(i < kFeatureDim);
      ++seen[i];
    }
  for (int i = 0; i < kFeatureDim; ++i) {
    INFO("feature " << i);
    CHECK(seen[i] == 1);
  }
  CHECK(part_dims() == std::vector<int>{7, 60, 48, 48, 50, 50});
}

TEST_CASE("part index lists match the Ego4o code's table", "[vqvae][parts]") {
  // ego4o-code.md §1: root 0-3, 193-195.
  CHECK(part_feature_indices(0) == std::vector<int>{0, 1, 2, 3, 193, 194, 195});
  // Head: ric of joint 3 first (10-12), then ... rot of joint 3 at 79-84, vel of joint 3 at 202-204.
  const auto& head = part_feature_indices(1);
  CHECK(std::vector<int>(head.begin(), head.begin() + 3) == std::vector<int>{10, 11, 12});
  CHECK(head[15] == 79);
  CHECK(head[45] == 202);
  CHECK(head.back() == 240);
  // Left arm: 40-42 (joint 13) ... 253-255 (joint 20 vel).
  CHECK(part_feature_indices(2).front() == 40);
  CHECK(part_feature_indices(2).back() == 255);
  CHECK(part_feature_indices(3).front() == 43);
  CHECK(part_feature_indices(3).back() == 258);
  // Legs end with their contacts.
  const auto& ll = part_feature_indices(4);
  const auto& rl = part_feature_indices(5);
  CHECK(std::vector<int>(ll.end() - 2, ll.end()) == std::vector<int>{259, 260});
  CHECK(std::vector<int>(rl.end() - 2, rl.end()) == std::vector<int>{261, 262});
  CHECK(ll.front() == 4);
  CHECK(rl.front() == 7);
  CHECK(part_joints(1) == std::vector<int>{3, 6, 9, 12, 15});
  CHECK_THROWS(part_feature_indices(6));
}

TEST_CASE("the shipped presets load and have the documented sizes", "[vqvae][config]") {
  const auto paper = load_vqvae_config(preset("vqvae-paper.yaml"));
  CHECK(paper.mode == VqvaeMode::kPart);
  CHECK(paper.width == 512);
  CHECK(paper.code_dim == 64);
  CHECK(paper.codebook_size == 4096);
  CHECK(paper.down_t == 2);
  CHECK(paper.depth == 3);
  CHECK(paper.dilation_growth == 3);
  CHECK(paper.train.batch == 128);
  CHECK(paper.train.lr == Approx(1e-4));
  CHECK(paper.latent_channels() == 384);
  CHECK(paper.frames_per_code() == 4);

  const auto cpu = load_vqvae_config(preset("vqvae-cpu.yaml"));
  CHECK(cpu.mode == VqvaeMode::kPart);
  CHECK(cpu.width < paper.width);
  // The holistic presets carry the part presets' budget: total latent width and total codes.
  for (const auto& [part_file, hol_file] : {std::pair{"vqvae-paper.yaml", "vqvae-holistic-paper.yaml"},
                                            std::pair{"vqvae-cpu.yaml", "vqvae-holistic-cpu.yaml"}}) {
    INFO(hol_file);
    const auto p = load_vqvae_config(preset(part_file));
    const auto h = load_vqvae_config(preset(hol_file));
    CHECK(h.mode == VqvaeMode::kHolistic);
    CHECK(h.num_parts() == 1);
    CHECK(h.latent_channels() == p.latent_channels());
    CHECK(h.codebook_size == p.codebook_size * p.num_parts());
    CHECK(h.width == p.width);
  }
}

TEST_CASE("VQ-VAE config survives a YAML round trip", "[vqvae][config]") {
  auto c = load_vqvae_config(preset("vqvae-cpu.yaml"));
  c.name = "round trip";
  c.train.lr = 1.2345678901234e-4;
  c.train.seed = 9876543210123ull;
  c.mode = VqvaeMode::kHolistic;
  c.latent_window_norm = false;
  c.train.lr_schedule = "cosine";
  c.train.lr_min = 1e-6;
  c.train.dropout = 0.25;
  c.train.feature_noise_std = 0.125;
  const auto dir = test::temp_dir("vqvae_config");
  save_vqvae_config(c, (dir / "c.yaml").string());
  const auto back = load_vqvae_config((dir / "c.yaml").string());
  nlohmann::json a, b;
  vqvae_config_to_json(c, a);
  vqvae_config_to_json(back, b);
  CHECK(a == b);
  CHECK(back.train.lr == c.train.lr);
  CHECK(back.train.seed == c.train.seed);
  CHECK(back.train.lr_schedule == "cosine");
  CHECK(back.train.lr_min == c.train.lr_min);
  CHECK(back.train.dropout == 0.25);
  CHECK(back.train.feature_noise_std == 0.125);
}

TEST_CASE("learning-rate schedules: constant, and a half cosine from lr to lr_min", "[vqvae][config]") {
  CHECK(scheduled_lr("constant", 1e-3, 0, 500, 1000) == 1e-3);
  CHECK(scheduled_lr("cosine", 1e-3, 1e-5, 0, 1000) == Approx(1e-3));
  CHECK(scheduled_lr("cosine", 1e-3, 1e-5, 500, 1000) == Approx(0.5 * (1e-3 + 1e-5)));
  CHECK(scheduled_lr("cosine", 1e-3, 1e-5, 250, 1000) == Approx(1e-5 + 0.5 * (1e-3 - 1e-5) * (1 + std::sqrt(0.5))));
  CHECK(scheduled_lr("cosine", 1e-3, 1e-5, 1000, 1000) == Approx(1e-5));
  CHECK(scheduled_lr("cosine", 1e-3, 1e-5, 2000, 1000) == Approx(1e-5));  // past the end: stays at lr_min
  double prev = 1;
  for (int s = 0; s <= 1000; s += 50) {
    const double lr = scheduled_lr("cosine", 1e-3, 0, s, 1000);
    CHECK(lr <= prev);
    prev = lr;
  }
}

TEST_CASE("VQ-VAE config errors name file, line and key", "[vqvae][config]") {
  const auto expect_error = [](const std::string& text, int line, const std::string& key) {
    INFO(text);
    try {
      parse_vqvae_config(text, "m.yaml");
      FAIL("expected an error");
    } catch (const core::ConfigError& e) {
      CHECK(e.file() == "m.yaml");
      CHECK(e.line() == line);
      CHECK(e.key() == key);
    }
  };
  expect_error("width: 64\nwidht: 3\n", 2, "widht");  // typo = unknown key
  expect_error("mode: part\ntrain:\n  lr: 0.1\n  bacth: 3\n", 4, "train.bacth");
  expect_error("code_dim: many\n", 1, "code_dim");  // wrong type
  expect_error("width: 64\nmode: hybrid\n", 2, "mode");
  expect_error("part_dims: [7, 60, 48, 48, 50]\n", 1, "part_dims");  // must match the split
  expect_error("train:\n  batch: 0\n", 2, "train.batch");
  expect_error("ema_decay: 1.5\n", 1, "ema_decay");
  expect_error("train:\n  lr_schedule: linear\n", 2, "train.lr_schedule");
  expect_error("train:\n  lr: 0.001\n  lr_min: 0.01\n", 3, "train.lr_min");
  expect_error("train:\n  dropout: 1.0\n", 2, "train.dropout");
  expect_error("train:\n  feature_noise_std: -0.1\n", 2, "train.feature_noise_std");
  expect_error("train:\n  feature_noise_std: .nan\n", 2, "train.feature_noise_std");
  CHECK_THROWS_WITH(load_vqvae_config("/nonexistent/v.yaml"), Catch::Contains("/nonexistent/v.yaml"));
  // Defaults apply to an empty mapping.
  const auto d = parse_vqvae_config("{}");
  CHECK(d.codebook_size == 4096);
  CHECK(d.train.dropout == 0.0);
  CHECK(d.train.feature_noise_std == 0.0);
}
