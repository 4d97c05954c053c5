// VQ-VAE model directories (save/load in one call), feature normalisation and batched reconstruction.
#pragma once

#include <ATen/core/Tensor.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipeline/model/vqvae_config.h"

namespace torch::nn {
class Module;
}

namespace ego4o::model {

class VqvaeImpl;

// A model directory is self-describing:
//   config.yaml  the VqvaeConfig (every key)      mean.npy / std.npy  the 263 normalisation statistics
//   weights.pt   torch archive of the module (parameters and codebook buffers)
//   model.json   kind ("vqvae-part" | "vqvae-holistic"), sizes, parameter count, training provenance;
//                written last, so its presence marks a complete directory.
inline constexpr const char* kVqvaeConfigFile = "config.yaml";
inline constexpr const char* kVqvaeWeightsFile = "weights.pt";
inline constexpr const char* kVqvaeMeanFile = "mean.npy";
inline constexpr const char* kVqvaeStdFile = "std.npy";
inline constexpr const char* kVqvaeInfoFile = "model.json";

struct LoadedVqvae {
  std::string dir;
  VqvaeConfig config;
  std::shared_ptr<VqvaeImpl> model;  // in eval mode
  at::Tensor mean, std;              // [263] float32
  nlohmann::json info;               // model.json
};

// Writes the directory (created if needed). `training` goes to model.json's "training" (provenance:
// dataset manifest hash, steps, final metrics ...).
void save_vqvae(const std::string& dir, VqvaeImpl& model, const at::Tensor& mean, const at::Tensor& std,
                const nlohmann::json& training = nlohmann::json::object());
// Throws std::runtime_error naming the file for anything missing or inconsistent.
LoadedVqvae load_vqvae(const std::string& dir);

// A model directory's mean.npy / std.npy: 263 finite values, and with `positive` (std) every one > 0. Throws
// std::runtime_error naming the file and the first bad index: a NaN there would turn every pose into NaN.
at::Tensor read_feature_stats(const std::string& file, bool positive);

// Torch module weights alone (used by save/load and the trainer's checkpoints).
void save_module_weights(torch::nn::Module& module, const std::string& file);
void load_module_weights(torch::nn::Module& module, const std::string& file);

// (raw - mean) / std and back; mean/std [263] broadcast over [.., 263].
at::Tensor normalise_features(const at::Tensor& raw, const at::Tensor& mean, const at::Tensor& std);
at::Tensor denormalise_features(const at::Tensor& normalised, const at::Tensor& mean, const at::Tensor& std);

// Copies the dataset loader's flat float buffers into tensors: [windows, frames, 263] and [n].
at::Tensor features_tensor(const std::vector<float>& data, int64_t windows, int64_t frames);
at::Tensor vector_tensor(const float* data, int64_t n);

// Encode-quantise-decode of normalised features [N, T, 263] in batches under InferenceMode, eval mode;
// returns normalised features [N, T, 263] (an ordinary tensor, usable with autograd afterwards).
at::Tensor reconstruct(VqvaeImpl& model, const at::Tensor& features, int64_t batch = 64);

// Normalised features [.., T, 263] -> global joints [.., T, 22, 3] m (de-normalise, recover_from_ric).
at::Tensor features_to_joints(const at::Tensor& normalised, const at::Tensor& mean, const at::Tensor& std);

}  // namespace ego4o::model
