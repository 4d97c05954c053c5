// Sizes and training settings of the multi-modal encoder and the IMUPoser baseline: plain structs <-> YAML/JSON (no
// libtorch).
#pragma once

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>

namespace ego4o::core {
class ConfigReader;
}

namespace ego4o::capture {

// Shared by both trainers, so that the peer baseline gets the same data, subsets and budget.
struct CaptureTrainSettings {
  double lr = 1e-4;                      // Adam (ego4o-code.md §2: constant; the baseline preset uses IMUPoser's 3e-4)
  std::string lr_schedule = "constant";  // or "cosine": lr -> lr_min over the run's total steps (model/lr_schedule.h)
  double lr_min = 0.0;
  int batch = 128;
  int epochs = 25;               // used when steps == 0; an epoch = floor(train windows / batch) steps
  int steps = 0;                 // optimiser steps; > 0 overrides epochs
  uint64_t seed = 1234;          // torch::manual_seed, the window sampler and the setup draws
  std::string setups = "train";  // what each training sample's active set is drawn from, uniformly (imu_setups.h)
  bool noisy_input = true;       // train on imu_noisy when the dataset has it (else clean imu)
  double grad_clip = 0.0;        // max global gradient norm; 0 = off (neither the code nor IMUPoser clips)
  // Decay of an exponential moving average of the weights, kept from step weight_ema_start on; validation
  // reports both, and the model written at the end holds the average. 0 = off (the paper and IMUPoser).
  double weight_ema = 0.0;
  int weight_ema_start = 0;
  int checkpoint_every = 1000;  // steps; 0 = only at a stop
  int log_every = 50;           // steps between progress lines
  int val_every = 0;            // steps between validations; 0 = once per epoch
  int val_max_windows = 0;      // validate on the first N val windows; 0 = all
  int threads = 2;              // torch intra-op threads
};

enum class EncoderLoss {
  kCode,   // CE + lambda * MSE of the decoded vs GT normalised 263-d features (the code release, lambda = 1)
  kPaper,  // CE + lambda * mean L2 joint error in mm of recover_from_ric(decoded) vs GT joints (Eq. 1, lambda = 0.001)
};

// The multi-modal encoder of ego4o-code.md §2 (defaults = the `paper` preset).
struct EncoderConfig {
  std::string name;
  int d_model = 512;  // width of the first stack and of every input token
  int heads = 4;
  int layers1 = 4;
  int ffn1 = 2048;
  int width2 = 256;  // Linear d_model -> width2, then the second stack
  int heads2 = 4;
  int layers2 = 3;
  int ffn2 = 1024;
  double dropout = 0.1;         // in every layer and after the positional encoding
  int text_dim = 512;           // CLIP ViT-B/32 pooled text feature (zeros until a later issue fills it)
  int image_dim = 512;          // CLIP ViT-B/32 image feature (zeros until a later issue fills it)
  bool slot_embedding = false;  // a learned per-slot vector added to the IMU tokens (the code has none)
  int max_token_steps = 64;     // length of the sinusoidal table: 2 + 6 * steps positions
  double gumbel_tau = 1.0;      // training: hard Gumbel-softmax, straight-through into the frozen decoder
  EncoderLoss loss = EncoderLoss::kCode;
  double lambda = 1.0;  // weight of the reconstruction term
  // How the reconstruction term turns logits into decoder latents: "gumbel" (hard Gumbel-softmax, straight-through;
  // the paper and the code) or "expected" (the softmax-weighted codebook mean, the daemon's decoding at run time).
  std::string recon_latents = "gumbel";
  // x MSE of root-relative joints (m) from recover_from_ric(decoded), beside the CE and the reconstruction
  // term, as in the VQ-VAE's and the baseline's losses (0 = off, as in the code release).
  double joint_loss_weight = 0.0;
  // Inference only (training ignores it): the logits are divided by it before `sample` or `expected` decoding
  // (argmax is unchanged). Above 1 it softens an encoder that is overconfident on subjects it has not seen;
  // calibrated by subject fold in docs/RESULTS.md ("Code temperature"). 1 = the paper's softmax. Bounded to
  // [0.01, 100] (kMinCodeTemperature, kMaxCodeTemperature): beyond, the softmax is argmax or uniform to float
  // precision, and far below it the scaled logits overflow.
  double code_temperature = 1.0;
  CaptureTrainSettings train;
};

inline constexpr double kMinCodeTemperature = 0.01;
inline constexpr double kMaxCodeTemperature = 100.0;

// IMUPoser's network (imu-synthesis.md §3), retrained on our data as the peer baseline.
struct BaselineConfig {
  std::string name;
  int input_dim = 60;  // 5 sites x (acc/30 (3) + R row-major (9))
  int hidden = 512;    // Linear 60 -> hidden + ReLU, LSTM width per direction
  int layers = 2;
  bool bidirectional = true;
  double input_dropout = 0.2;      // on the 60-d input (TransPose/IMUPoser RNN)
  double joint_loss_weight = 1.0;  // x MSE of root-relative joints (m) from recover_from_ric, beside the feature MSE
  CaptureTrainSettings train;      // lr default 3e-4 (IMUPoser)
};

std::string to_string(EncoderLoss loss);  // "code" | "paper"

// Read one mapping; unknown keys rejected, errors name file:line:key. `base` supplies the defaults.
EncoderConfig read_encoder_config(core::ConfigReader& reader, const EncoderConfig& base = {});
EncoderConfig load_encoder_config(const std::string& yaml_file);
EncoderConfig parse_encoder_config(const std::string& yaml_text, const std::string& name = "<string>");
std::string encoder_config_to_yaml(const EncoderConfig& cfg);
void save_encoder_config(const EncoderConfig& cfg, const std::string& yaml_file);
void encoder_config_to_json(const EncoderConfig& cfg, nlohmann::json& out);

BaselineConfig default_baseline_config();  // train.lr = 3e-4
BaselineConfig read_baseline_config(core::ConfigReader& reader, const BaselineConfig& base = default_baseline_config());
BaselineConfig load_baseline_config(const std::string& yaml_file);
BaselineConfig parse_baseline_config(const std::string& yaml_text, const std::string& name = "<string>");
std::string baseline_config_to_yaml(const BaselineConfig& cfg);
void save_baseline_config(const BaselineConfig& cfg, const std::string& yaml_file);
void baseline_config_to_json(const BaselineConfig& cfg, nlohmann::json& out);

}  // namespace ego4o::capture
