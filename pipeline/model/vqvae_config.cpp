// VQ-VAE configuration: YAML reading with validation, YAML and JSON writing.
#include "pipeline/model/vqvae_config.h"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "pipeline/core/config.h"
#include "pipeline/model/lr_schedule.h"
#include "pipeline/model/vqvae_parts.h"

namespace ego4o::model {

std::string to_string(VqvaeMode mode) { return mode == VqvaeMode::kPart ? "part" : "holistic"; }

namespace {

void positive(core::ConfigReader& r, const std::string& key, int& v, int max_value = 1 << 30) {
  r.get(key, v);
  r.check(v > 0 && v <= max_value, key, "must be in [1, " + std::to_string(max_value) + "], got " + std::to_string(v));
}

void non_negative(core::ConfigReader& r, const std::string& key, int& v) {
  r.get(key, v);
  r.check(v >= 0, key, "must be >= 0, got " + std::to_string(v));
}

VqvaeTrainSettings read_train(core::ConfigReader r, VqvaeTrainSettings t) {
  r.get("lr", t.lr);
  r.check(t.lr > 0 && t.lr < 1, "lr", "must be in (0, 1)");
  read_lr_schedule(r, t.lr, t.lr_schedule, t.lr_min);
  positive(r, "batch", t.batch);
  non_negative(r, "steps", t.steps);
  r.get("joint_loss_weight", t.joint_loss_weight);
  r.check(t.joint_loss_weight >= 0, "joint_loss_weight", "must be >= 0");
  r.get("dropout", t.dropout);
  r.check(t.dropout >= 0 && t.dropout < 1, "dropout", "must be in [0, 1)");
  r.get("feature_noise_std", t.feature_noise_std);
  r.check(t.feature_noise_std >= 0 && t.feature_noise_std <= 10, "feature_noise_std", "must be in [0, 10]");
  r.get("seed", t.seed);
  non_negative(r, "checkpoint_every", t.checkpoint_every);
  positive(r, "log_every", t.log_every);
  non_negative(r, "val_every", t.val_every);
  non_negative(r, "val_max_windows", t.val_max_windows);
  positive(r, "threads", t.threads, 256);
  r.finish();
  return t;
}

}  // namespace

VqvaeConfig read_vqvae_config(core::ConfigReader& r, const VqvaeConfig& base) {
  VqvaeConfig c = base;
  r.get("name", c.name);
  std::string mode = to_string(c.mode);
  r.get("mode", mode);
  if (mode == "part") {
    c.mode = VqvaeMode::kPart;
  } else if (mode == "holistic") {
    c.mode = VqvaeMode::kHolistic;
  } else {
    r.fail("mode", "must be 'part' or 'holistic', got '" + mode + "'");
  }
  r.get("feature_dim", c.feature_dim);
  r.check(c.feature_dim == kFeatureDim, "feature_dim", "must be 263 (HumanML3D features)");
  r.get("part_dims", c.part_dims);
  r.check(c.part_dims == part_dims(), "part_dims", "must be [7, 60, 48, 48, 50, 50], the split of vqvae_parts.h");
  positive(r, "width", c.width, 8192);
  positive(r, "code_dim", c.code_dim, 8192);
  positive(r, "codebook_size", c.codebook_size, 1 << 20);
  positive(r, "down_t", c.down_t, 6);
  positive(r, "depth", c.depth, 16);
  positive(r, "dilation_growth", c.dilation_growth, 16);
  r.get("latent_window_norm", c.latent_window_norm);
  r.get("ema_decay", c.ema_decay);
  r.check(c.ema_decay > 0 && c.ema_decay < 1, "ema_decay", "must be in (0, 1)");
  r.get("commit_beta", c.commit_beta);
  r.check(c.commit_beta >= 0, "commit_beta", "must be >= 0");
  c.train = read_train(r.child("train"), c.train);
  r.finish();
  return c;
}

VqvaeConfig load_vqvae_config(const std::string& yaml_file) {
  auto r = core::ConfigReader::load_file(yaml_file);
  return read_vqvae_config(r);
}

VqvaeConfig parse_vqvae_config(const std::string& yaml_text, const std::string& name) {
  auto r = core::ConfigReader::from_string(yaml_text, name);
  return read_vqvae_config(r);
}

std::string vqvae_config_to_yaml(const VqvaeConfig& c) {
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  e << YAML::BeginMap;
  e << YAML::Key << "name" << YAML::Value << c.name;
  e << YAML::Key << "mode" << YAML::Value << to_string(c.mode);
  e << YAML::Key << "feature_dim" << YAML::Value << c.feature_dim;
  e << YAML::Key << "part_dims" << YAML::Value << YAML::Flow << c.part_dims;
  e << YAML::Key << "width" << YAML::Value << c.width;
  e << YAML::Key << "code_dim" << YAML::Value << c.code_dim;
  e << YAML::Key << "codebook_size" << YAML::Value << c.codebook_size;
  e << YAML::Key << "down_t" << YAML::Value << c.down_t;
  e << YAML::Key << "depth" << YAML::Value << c.depth;
  e << YAML::Key << "dilation_growth" << YAML::Value << c.dilation_growth;
  e << YAML::Key << "latent_window_norm" << YAML::Value << c.latent_window_norm;
  e << YAML::Key << "ema_decay" << YAML::Value << c.ema_decay;
  e << YAML::Key << "commit_beta" << YAML::Value << c.commit_beta;
  const auto& t = c.train;
  e << YAML::Key << "train" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "lr" << YAML::Value << t.lr;
  e << YAML::Key << "lr_schedule" << YAML::Value << t.lr_schedule;
  e << YAML::Key << "lr_min" << YAML::Value << t.lr_min;
  e << YAML::Key << "batch" << YAML::Value << t.batch;
  e << YAML::Key << "steps" << YAML::Value << t.steps;
  e << YAML::Key << "joint_loss_weight" << YAML::Value << t.joint_loss_weight;
  e << YAML::Key << "dropout" << YAML::Value << t.dropout;
  e << YAML::Key << "feature_noise_std" << YAML::Value << t.feature_noise_std;
  e << YAML::Key << "seed" << YAML::Value << t.seed;
  e << YAML::Key << "checkpoint_every" << YAML::Value << t.checkpoint_every;
  e << YAML::Key << "log_every" << YAML::Value << t.log_every;
  e << YAML::Key << "val_every" << YAML::Value << t.val_every;
  e << YAML::Key << "val_max_windows" << YAML::Value << t.val_max_windows;
  e << YAML::Key << "threads" << YAML::Value << t.threads;
  e << YAML::EndMap;
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

void save_vqvae_config(const VqvaeConfig& cfg, const std::string& yaml_file) {
  std::ofstream f(yaml_file);
  if (!f) throw std::runtime_error(yaml_file + ": cannot be written");
  f << "# ego4o VQ-VAE configuration (written by save_vqvae_config; every key is listed)\n";
  f << vqvae_config_to_yaml(cfg);
  if (!f) throw std::runtime_error(yaml_file + ": write failed");
}

void vqvae_config_to_json(const VqvaeConfig& c, nlohmann::json& j) {
  const auto& t = c.train;
  j = {{"name", c.name},
       {"mode", to_string(c.mode)},
       {"feature_dim", c.feature_dim},
       {"part_dims", c.part_dims},
       {"width", c.width},
       {"code_dim", c.code_dim},
       {"codebook_size", c.codebook_size},
       {"down_t", c.down_t},
       {"depth", c.depth},
       {"dilation_growth", c.dilation_growth},
       {"latent_window_norm", c.latent_window_norm},
       {"ema_decay", c.ema_decay},
       {"commit_beta", c.commit_beta},
       {"train",
        {{"lr", t.lr},
         {"lr_schedule", t.lr_schedule},
         {"lr_min", t.lr_min},
         {"batch", t.batch},
         {"steps", t.steps},
         {"joint_loss_weight", t.joint_loss_weight},
         {"dropout", t.dropout},
         {"feature_noise_std", t.feature_noise_std},
         {"seed", t.seed},
         {"checkpoint_every", t.checkpoint_every},
         {"log_every", t.log_every},
         {"val_every", t.val_every},
         {"val_max_windows", t.val_max_windows},
         {"threads", t.threads}}}};
}

int VqvaeConfig::decoder_context_codes() const {
  // Radius in output frames, layer by layer (all convolutions k3, "same" padding): in_conv at the code
  // rate; per up level the Resnet1D's dilated k3 convolutions (radius = dilation) then, after the x2
  // nearest up-sampling, a k3 conv; mid_conv and out_conv at the frame rate.
  int dilation_sum = 0;
  for (int d = 0, g = 1; d < depth; ++d, g *= dilation_growth) dilation_sum += g;
  const int fpc = frames_per_code();
  int radius_frames = fpc;  // in_conv
  for (int level = 0, scale = fpc; level < down_t; ++level, scale /= 2) {
    radius_frames += dilation_sum * scale + scale / 2;
  }
  radius_frames += 2;  // mid_conv, out_conv
  // A frame at the start of its code reaches back ceil(radius / fpc) codes (frames later in a code fewer;
  // measured bit for bit in tests/test_capture_estimator.cpp).
  return (radius_frames + fpc - 1) / fpc;
}

}  // namespace ego4o::model
