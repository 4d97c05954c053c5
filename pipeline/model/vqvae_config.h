// VQ-VAE sizes and training settings: a plain struct loaded from / saved to YAML, and JSON for model.json (no
// libtorch).
#pragma once

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

namespace ego4o::core {
class ConfigReader;
}

namespace ego4o::model {

enum class VqvaeMode { kPart, kHolistic };

struct VqvaeTrainSettings {
  double lr = 1e-4;                      // Adam (ego4o-code.md §1: constant, the StepLR never fires)
  std::string lr_schedule = "constant";  // or "cosine": lr -> lr_min over `steps` (lr_schedule.h)
  double lr_min = 0.0;
  int batch = 128;
  int steps = 28000;               // optimiser steps (≈30 epochs of Nymeria, ego4o-code.md §1)
  double joint_loss_weight = 0.0;  // x MSE of root-relative joints (m) via recover_from_ric; 0 = code's loss
  // Regularisers against over-fitting the few training subjects; neither is in the seed or the code release,
  // and 0 turns each off (docs/RESULTS.md, "Regularisation").
  double dropout = 0.0;            // on each residual branch before its sum, training only (MoMask's ResConv1DBlock)
  double feature_noise_std = 0.0;  // Gaussian noise on the normalised input features; the targets stay clean
  uint64_t seed = 1234;            // torch::manual_seed and the batch sampler
  int checkpoint_every = 1000;     // steps; 0 = only at the end / at a stop
  int log_every = 50;              // steps between progress lines
  int val_every = 0;               // steps between validations; 0 = once per epoch
  int val_max_windows = 0;         // validate on the first N val windows; 0 = all
  int threads = 2;                 // torch intra-op threads
};

struct VqvaeConfig {
  std::string name;  // preset name, for logs and model.json
  VqvaeMode mode = VqvaeMode::kPart;
  int feature_dim = 263;
  std::vector<int> part_dims = {7, 60, 48, 48, 50, 50};  // must equal the split (vqvae_parts.h)
  int width = 512;                                       // conv channels of encoders and decoder
  int code_dim = 64;                                     // d per part (holistic: the one code's dim)
  int codebook_size = 4096;                              // codes per part codebook (holistic: the one codebook)
  int down_t = 2;                                        // T' = T / 2^down_t
  int depth = 3;                                         // residual blocks per Resnet1D
  int dilation_growth = 3;                               // dilations growth^(depth-1) .. 1 = 9, 3, 1
  bool latent_window_norm = true;  // divide each part's latent by its Frobenius norm over d x T' (ego4o-code.md §1)
  double ema_decay = 0.99;         // codebook EMA mu (vqvae.md §2)
  double commit_beta = 1.0;        // x sum over parts of the commitment MSE (the code's weight, ego4o-code.md §1)
  VqvaeTrainSettings train;

  int num_parts() const { return mode == VqvaeMode::kPart ? static_cast<int>(part_dims.size()) : 1; }
  int latent_channels() const { return num_parts() * code_dim; }  // decoder input channels
  int frames_per_code() const { return 1 << down_t; }
  // How many codes before a frame's own code the decoder reads (its left receptive field, from the
  // layer sizes of DecoderImpl): decoding only the last n + decoder_context_codes() codes of a window
  // gives the same last n * frames_per_code() frames as decoding the whole window.
  int decoder_context_codes() const;
};

std::string to_string(VqvaeMode mode);  // "part" | "holistic"

// Reads the keys of one mapping (the whole file, or a block of a larger config); validates every value
// with file:line:key errors and rejects unknown keys. `base` supplies the defaults.
VqvaeConfig read_vqvae_config(core::ConfigReader& reader, const VqvaeConfig& base = {});
VqvaeConfig load_vqvae_config(const std::string& yaml_file);
VqvaeConfig parse_vqvae_config(const std::string& yaml_text, const std::string& name = "<string>");

// Every key, written so that load_vqvae_config reads back the same struct.
std::string vqvae_config_to_yaml(const VqvaeConfig& cfg);
void save_vqvae_config(const VqvaeConfig& cfg, const std::string& yaml_file);
void vqvae_config_to_json(const VqvaeConfig& cfg, nlohmann::json& out);

}  // namespace ego4o::model
