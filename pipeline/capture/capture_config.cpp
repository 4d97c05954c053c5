// Encoder and baseline configurations: YAML reading with validation, YAML and JSON writing.
#include "pipeline/capture/capture_config.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "pipeline/capture/imu_setups.h"
#include "pipeline/core/config.h"
#include "pipeline/model/lr_schedule.h"

namespace ego4o::capture {

std::string to_string(EncoderLoss loss) { return loss == EncoderLoss::kCode ? "code" : "paper"; }

namespace {

void positive(core::ConfigReader& r, const std::string& key, int& v, int max_value = 1 << 30) {
  r.get(key, v);
  r.check(v > 0 && v <= max_value, key, "must be in [1, " + std::to_string(max_value) + "], got " + std::to_string(v));
}

void non_negative(core::ConfigReader& r, const std::string& key, int& v) {
  r.get(key, v);
  r.check(v >= 0, key, "must be >= 0, got " + std::to_string(v));
}

void probability(core::ConfigReader& r, const std::string& key, double& v) {
  r.get(key, v);
  r.check(v >= 0 && v < 1, key, "must be in [0, 1)");
}

CaptureTrainSettings read_train(core::ConfigReader r, CaptureTrainSettings t) {
  r.get("lr", t.lr);
  r.check(t.lr > 0 && t.lr < 1, "lr", "must be in (0, 1)");
  model::read_lr_schedule(r, t.lr, t.lr_schedule, t.lr_min);
  positive(r, "batch", t.batch);
  non_negative(r, "epochs", t.epochs);
  non_negative(r, "steps", t.steps);
  r.check(t.steps > 0 || t.epochs > 0, "steps", "steps or epochs must be > 0");
  r.get("seed", t.seed);
  r.get("setups", t.setups);
  try {
    parse_setups(t.setups);
  } catch (const std::invalid_argument& e) {
    r.fail("setups", e.what());
  }
  r.get("noisy_input", t.noisy_input);
  r.get("grad_clip", t.grad_clip);
  r.check(t.grad_clip >= 0, "grad_clip", "must be >= 0");
  probability(r, "weight_ema", t.weight_ema);
  non_negative(r, "weight_ema_start", t.weight_ema_start);
  non_negative(r, "checkpoint_every", t.checkpoint_every);
  positive(r, "log_every", t.log_every);
  non_negative(r, "val_every", t.val_every);
  non_negative(r, "val_max_windows", t.val_max_windows);
  positive(r, "threads", t.threads, 256);
  r.finish();
  return t;
}

void emit_train(YAML::Emitter& e, const CaptureTrainSettings& t) {
  e << YAML::Key << "train" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "lr" << YAML::Value << t.lr;
  e << YAML::Key << "lr_schedule" << YAML::Value << t.lr_schedule;
  e << YAML::Key << "lr_min" << YAML::Value << t.lr_min;
  e << YAML::Key << "batch" << YAML::Value << t.batch;
  e << YAML::Key << "epochs" << YAML::Value << t.epochs;
  e << YAML::Key << "steps" << YAML::Value << t.steps;
  e << YAML::Key << "seed" << YAML::Value << t.seed;
  e << YAML::Key << "setups" << YAML::Value << t.setups;
  e << YAML::Key << "noisy_input" << YAML::Value << t.noisy_input;
  e << YAML::Key << "grad_clip" << YAML::Value << t.grad_clip;
  e << YAML::Key << "weight_ema" << YAML::Value << t.weight_ema;
  e << YAML::Key << "weight_ema_start" << YAML::Value << t.weight_ema_start;
  e << YAML::Key << "checkpoint_every" << YAML::Value << t.checkpoint_every;
  e << YAML::Key << "log_every" << YAML::Value << t.log_every;
  e << YAML::Key << "val_every" << YAML::Value << t.val_every;
  e << YAML::Key << "val_max_windows" << YAML::Value << t.val_max_windows;
  e << YAML::Key << "threads" << YAML::Value << t.threads;
  e << YAML::EndMap;
}

nlohmann::json train_json(const CaptureTrainSettings& t) {
  return {{"lr", t.lr},
          {"lr_schedule", t.lr_schedule},
          {"lr_min", t.lr_min},
          {"batch", t.batch},
          {"epochs", t.epochs},
          {"steps", t.steps},
          {"seed", t.seed},
          {"setups", t.setups},
          {"noisy_input", t.noisy_input},
          {"grad_clip", t.grad_clip},
          {"weight_ema", t.weight_ema},
          {"weight_ema_start", t.weight_ema_start},
          {"checkpoint_every", t.checkpoint_every},
          {"log_every", t.log_every},
          {"val_every", t.val_every},
          {"val_max_windows", t.val_max_windows},
          {"threads", t.threads}};
}

void write_file(const std::string& file, const std::string& title, const std::string& yaml) {
  std::ofstream f(file);
  if (!f) throw std::runtime_error(file + ": cannot be written");
  f << "# " << title << " (every key is listed)\n" << yaml;
  if (!f) throw std::runtime_error(file + ": write failed");
}

}  // namespace

EncoderConfig read_encoder_config(core::ConfigReader& r, const EncoderConfig& base) {
  EncoderConfig c = base;
  r.get("name", c.name);
  positive(r, "d_model", c.d_model, 8192);
  positive(r, "heads", c.heads, 256);
  r.check(c.d_model % c.heads == 0, "heads", "must divide d_model");
  positive(r, "layers1", c.layers1, 64);
  positive(r, "ffn1", c.ffn1, 1 << 16);
  positive(r, "width2", c.width2, 8192);
  positive(r, "heads2", c.heads2, 256);
  r.check(c.width2 % c.heads2 == 0, "heads2", "must divide width2");
  non_negative(r, "layers2", c.layers2);
  positive(r, "ffn2", c.ffn2, 1 << 16);
  probability(r, "dropout", c.dropout);
  positive(r, "text_dim", c.text_dim, 8192);
  positive(r, "image_dim", c.image_dim, 8192);
  r.get("slot_embedding", c.slot_embedding);
  positive(r, "max_token_steps", c.max_token_steps, 4096);
  r.get("gumbel_tau", c.gumbel_tau);
  r.check(c.gumbel_tau > 0, "gumbel_tau", "must be > 0");
  std::string loss = to_string(c.loss);
  r.get("loss", loss);
  if (loss == "code") {
    c.loss = EncoderLoss::kCode;
  } else if (loss == "paper") {
    c.loss = EncoderLoss::kPaper;
  } else {
    r.fail("loss", "must be 'code' or 'paper', got '" + loss + "'");
  }
  r.get("lambda", c.lambda);
  r.check(c.lambda >= 0, "lambda", "must be >= 0");
  r.get("recon_latents", c.recon_latents);
  r.check(c.recon_latents == "gumbel" || c.recon_latents == "expected", "recon_latents",
          "must be 'gumbel' or 'expected', got '" + c.recon_latents + "'");
  r.get("joint_loss_weight", c.joint_loss_weight);
  r.check(c.joint_loss_weight >= 0, "joint_loss_weight", "must be >= 0");
  r.get("code_temperature", c.code_temperature);
  r.check(c.code_temperature >= kMinCodeTemperature && c.code_temperature <= kMaxCodeTemperature, "code_temperature",
          fmt::format("must be in [{:g}, {:g}]", kMinCodeTemperature, kMaxCodeTemperature));
  c.train = read_train(r.child("train"), c.train);
  r.finish();
  return c;
}

EncoderConfig load_encoder_config(const std::string& yaml_file) {
  auto r = core::ConfigReader::load_file(yaml_file);
  return read_encoder_config(r);
}

EncoderConfig parse_encoder_config(const std::string& yaml_text, const std::string& name) {
  auto r = core::ConfigReader::from_string(yaml_text, name);
  return read_encoder_config(r);
}

std::string encoder_config_to_yaml(const EncoderConfig& c) {
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  e << YAML::BeginMap;
  e << YAML::Key << "name" << YAML::Value << c.name;
  e << YAML::Key << "d_model" << YAML::Value << c.d_model;
  e << YAML::Key << "heads" << YAML::Value << c.heads;
  e << YAML::Key << "layers1" << YAML::Value << c.layers1;
  e << YAML::Key << "ffn1" << YAML::Value << c.ffn1;
  e << YAML::Key << "width2" << YAML::Value << c.width2;
  e << YAML::Key << "heads2" << YAML::Value << c.heads2;
  e << YAML::Key << "layers2" << YAML::Value << c.layers2;
  e << YAML::Key << "ffn2" << YAML::Value << c.ffn2;
  e << YAML::Key << "dropout" << YAML::Value << c.dropout;
  e << YAML::Key << "text_dim" << YAML::Value << c.text_dim;
  e << YAML::Key << "image_dim" << YAML::Value << c.image_dim;
  e << YAML::Key << "slot_embedding" << YAML::Value << c.slot_embedding;
  e << YAML::Key << "max_token_steps" << YAML::Value << c.max_token_steps;
  e << YAML::Key << "gumbel_tau" << YAML::Value << c.gumbel_tau;
  e << YAML::Key << "loss" << YAML::Value << to_string(c.loss);
  e << YAML::Key << "lambda" << YAML::Value << c.lambda;
  e << YAML::Key << "recon_latents" << YAML::Value << c.recon_latents;
  e << YAML::Key << "joint_loss_weight" << YAML::Value << c.joint_loss_weight;
  e << YAML::Key << "code_temperature" << YAML::Value << c.code_temperature;
  emit_train(e, c.train);
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

void save_encoder_config(const EncoderConfig& cfg, const std::string& yaml_file) {
  write_file(yaml_file, "ego4o multi-modal encoder configuration (written by save_encoder_config)",
             encoder_config_to_yaml(cfg));
}

void encoder_config_to_json(const EncoderConfig& c, nlohmann::json& j) {
  j = {{"name", c.name},
       {"d_model", c.d_model},
       {"heads", c.heads},
       {"layers1", c.layers1},
       {"ffn1", c.ffn1},
       {"width2", c.width2},
       {"heads2", c.heads2},
       {"layers2", c.layers2},
       {"ffn2", c.ffn2},
       {"dropout", c.dropout},
       {"text_dim", c.text_dim},
       {"image_dim", c.image_dim},
       {"slot_embedding", c.slot_embedding},
       {"max_token_steps", c.max_token_steps},
       {"gumbel_tau", c.gumbel_tau},
       {"loss", to_string(c.loss)},
       {"lambda", c.lambda},
       {"recon_latents", c.recon_latents},
       {"joint_loss_weight", c.joint_loss_weight},
       {"code_temperature", c.code_temperature},
       {"train", train_json(c.train)}};
}

BaselineConfig default_baseline_config() {
  BaselineConfig c;
  c.train.lr = 3e-4;
  return c;
}

BaselineConfig read_baseline_config(core::ConfigReader& r, const BaselineConfig& base) {
  BaselineConfig c = base;
  r.get("name", c.name);
  r.get("input_dim", c.input_dim);
  r.check(c.input_dim == 60, "input_dim", "must be 60 (5 sites x (3 acc + 9 rotation))");
  positive(r, "hidden", c.hidden, 8192);
  positive(r, "layers", c.layers, 16);
  r.get("bidirectional", c.bidirectional);
  probability(r, "input_dropout", c.input_dropout);
  r.get("joint_loss_weight", c.joint_loss_weight);
  r.check(c.joint_loss_weight >= 0, "joint_loss_weight", "must be >= 0");
  c.train = read_train(r.child("train"), c.train);
  r.finish();
  return c;
}

BaselineConfig load_baseline_config(const std::string& yaml_file) {
  auto r = core::ConfigReader::load_file(yaml_file);
  return read_baseline_config(r);
}

BaselineConfig parse_baseline_config(const std::string& yaml_text, const std::string& name) {
  auto r = core::ConfigReader::from_string(yaml_text, name);
  return read_baseline_config(r);
}

std::string baseline_config_to_yaml(const BaselineConfig& c) {
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  e << YAML::BeginMap;
  e << YAML::Key << "name" << YAML::Value << c.name;
  e << YAML::Key << "input_dim" << YAML::Value << c.input_dim;
  e << YAML::Key << "hidden" << YAML::Value << c.hidden;
  e << YAML::Key << "layers" << YAML::Value << c.layers;
  e << YAML::Key << "bidirectional" << YAML::Value << c.bidirectional;
  e << YAML::Key << "input_dropout" << YAML::Value << c.input_dropout;
  e << YAML::Key << "joint_loss_weight" << YAML::Value << c.joint_loss_weight;
  emit_train(e, c.train);
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

void save_baseline_config(const BaselineConfig& cfg, const std::string& yaml_file) {
  write_file(yaml_file, "ego4o IMUPoser baseline configuration (written by save_baseline_config)",
             baseline_config_to_yaml(cfg));
}

void baseline_config_to_json(const BaselineConfig& c, nlohmann::json& j) {
  j = {{"name", c.name},
       {"input_dim", c.input_dim},
       {"hidden", c.hidden},
       {"layers", c.layers},
       {"bidirectional", c.bidirectional},
       {"input_dropout", c.input_dropout},
       {"joint_loss_weight", c.joint_loss_weight},
       {"train", train_json(c.train)}};
}

}  // namespace ego4o::capture
