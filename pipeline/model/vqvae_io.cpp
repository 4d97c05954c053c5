// Saving and loading VQ-VAE model directories; normalisation helpers; batched reconstruction.
#include "pipeline/model/vqvae_io.h"

#include <torch/torch.h>
#include <torch/version.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "pipeline/core/config.h"
#include "pipeline/core/npy.h"
#include "pipeline/model/recover.h"
#include "pipeline/model/vqvae.h"
#include "pipeline/model/vqvae_parts.h"

namespace ego4o::model {

namespace fs = std::filesystem;

void save_module_weights(torch::nn::Module& module, const std::string& file) {
  try {
    torch::serialize::OutputArchive archive;
    module.save(archive);
    archive.save_to(file);
  } catch (const c10::Error& e) {
    throw std::runtime_error(file + ": cannot write weights: " + e.what_without_backtrace());
  }
}

void load_module_weights(torch::nn::Module& module, const std::string& file) {
  if (!fs::exists(file)) throw std::runtime_error(file + ": weights file missing");
  // Module::load replaces each tensor with the stored one whatever its shape (Tensor::set_), so the shapes
  // are compared afterwards: weights of another architecture must not load silently.
  std::vector<std::pair<std::string, std::vector<int64_t>>> shapes;
  for (const auto& kv : module.named_parameters()) shapes.emplace_back(kv.key(), kv.value().sizes().vec());
  for (const auto& kv : module.named_buffers()) shapes.emplace_back(kv.key(), kv.value().sizes().vec());
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(file);
    module.load(archive);
  } catch (const c10::Error& e) {
    throw std::runtime_error(file + ": weights do not fit the model: " + e.what_without_backtrace());
  } catch (const std::exception& e) {  // a damaged archive can fail in TorchScript's parser, not as a c10::Error
    throw std::runtime_error(file + ": not a readable weights file: " + e.what());
  }
  const auto params = module.named_parameters();
  const auto buffers = module.named_buffers();
  for (const auto& [name, shape] : shapes) {
    const auto* t = params.find(name);
    if (!t) t = buffers.find(name);
    if (!t || t->sizes().vec() != shape) {
      std::ostringstream s;
      s << file << ": weights do not fit the model: '" << name << "' has shape " << (t ? t->sizes() : at::IntArrayRef{})
        << ", the model expects " << at::IntArrayRef(shape);
      throw std::runtime_error(s.str());
    }
    // A NaN or inf in one weight loads without complaint and turns every pose into NaN or nonsense downstream.
    if (t->is_floating_point() && !torch::isfinite(*t).all().item<bool>()) {
      const int64_t bad = (~torch::isfinite(t->detach().reshape({-1}))).nonzero()[0].item<int64_t>();
      throw std::runtime_error(file + ": '" + name + "' holds a non-finite value (at flat index " +
                               std::to_string(bad) + "): the weights are damaged");
    }
  }
}

namespace {

std::vector<float> to_vector(const at::Tensor& t, const std::string& what) {
  const auto c = t.detach().to(torch::kFloat).contiguous().view({-1});
  if (c.numel() != kFeatureDim) throw std::invalid_argument(what + " must have 263 values");
  return {c.data_ptr<float>(), c.data_ptr<float>() + c.numel()};
}

}  // namespace

at::Tensor read_feature_stats(const std::string& file, bool positive) {
  const core::NpyArray a = core::read_npy(file);
  if (a.size() != kFeatureDim)
    throw std::runtime_error(file + ": expected 263 values, got " + std::to_string(a.size()));
  std::vector<float> v(a.data.begin(), a.data.end());
  for (size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i]) || (positive && !(v[i] > 0))) {
      throw std::runtime_error(file + ": value " + std::to_string(i) + " is " + std::to_string(a.data[i]) +
                               (positive ? " (must be finite and > 0)" : " (must be finite)"));
    }
  }
  return torch::tensor(v, torch::kFloat);
}

void save_vqvae(const std::string& dir, VqvaeImpl& model, const at::Tensor& mean, const at::Tensor& std,
                const nlohmann::json& training) {
  fs::create_directories(dir);
  const fs::path d(dir);
  fs::remove(d / kVqvaeInfoFile);  // a half-written directory must not look complete
  save_vqvae_config(model.config(), (d / kVqvaeConfigFile).string());
  core::write_npy_f32((d / kVqvaeMeanFile).string(), {kFeatureDim}, to_vector(mean, "mean"));
  core::write_npy_f32((d / kVqvaeStdFile).string(), {kFeatureDim}, to_vector(std, "std"));
  save_module_weights(model, (d / kVqvaeWeightsFile).string());

  const auto& cfg = model.config();
  nlohmann::json info;
  info["format"] = "ego4o-model";
  info["format_version"] = 1;
  info["kind"] = model.kind();
  info["parts"] = model.num_parts();
  std::vector<std::vector<int>> idx;
  std::vector<std::string> names;
  for (int p = 0; p < model.num_parts(); ++p) {
    idx.push_back(model.part_indices(p));
    names.emplace_back(model.num_parts() == 1 ? "body" : std::string(kPartNames[p]));
  }
  info["part_names"] = names;
  info["part_feature_indices"] = idx;
  info["feature_dim"] = kFeatureDim;
  info["code_dim"] = cfg.code_dim;
  info["codebook_size"] = cfg.codebook_size;
  info["latent_channels"] = cfg.latent_channels();
  info["frames_per_code"] = cfg.frames_per_code();
  info["width"] = cfg.width;
  info["parameters"] = model.parameter_count();
  info["codebook_alive"] = model.codebook_alive();
  nlohmann::json cj;
  vqvae_config_to_json(cfg, cj);
  info["config"] = cj;
  info["files"] = {
      {"config", kVqvaeConfigFile}, {"weights", kVqvaeWeightsFile}, {"mean", kVqvaeMeanFile}, {"std", kVqvaeStdFile}};
  info["libtorch"] = TORCH_VERSION;
  info["training"] = training;
  const auto info_file = (d / kVqvaeInfoFile).string();
  std::ofstream f(info_file);
  f << info.dump(2) << "\n";
  f.close();  // the last flush can fail (a full disk): checked after it
  if (!f) throw std::runtime_error(info_file + ": write failed");
}

LoadedVqvae load_vqvae(const std::string& dir) {
  const fs::path d(dir);
  LoadedVqvae out;
  out.dir = dir;
  const auto info_file = (d / kVqvaeInfoFile).string();
  std::ifstream f(info_file);
  if (!f) throw std::runtime_error(info_file + ": missing (not a complete model directory)");
  try {
    out.info = nlohmann::json::parse(f);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(info_file + ": not valid JSON: " + e.what());
  }
  out.config = load_vqvae_config((d / kVqvaeConfigFile).string());
  std::string kind;
  try {
    kind = out.info.value("kind", "");
  } catch (const nlohmann::json::exception& e) {  // a kind that is not a string, a model.json that is not an object
    throw std::runtime_error(info_file + ": " + e.what());
  }
  out.model = make_vqvae(out.config);
  if (kind != out.model->kind()) {
    throw std::runtime_error(info_file + ": kind '" + kind + "' does not match config.yaml mode '" +
                             to_string(out.config.mode) + "'");
  }
  load_module_weights(*out.model, (d / kVqvaeWeightsFile).string());
  out.model->eval();
  out.mean = read_feature_stats((d / kVqvaeMeanFile).string(), false);
  out.std = read_feature_stats((d / kVqvaeStdFile).string(), true);
  return out;
}

at::Tensor normalise_features(const at::Tensor& raw, const at::Tensor& mean, const at::Tensor& std) {
  TORCH_CHECK(raw.size(-1) == kFeatureDim && mean.numel() == kFeatureDim && std.numel() == kFeatureDim,
              "normalise_features: expected [.., 263] and two [263] statistics");
  return (raw - mean.reshape({kFeatureDim})) / std.reshape({kFeatureDim});
}

at::Tensor denormalise_features(const at::Tensor& normalised, const at::Tensor& mean, const at::Tensor& std) {
  TORCH_CHECK(normalised.size(-1) == kFeatureDim && mean.numel() == kFeatureDim && std.numel() == kFeatureDim,
              "denormalise_features: expected [.., 263] and two [263] statistics");
  return normalised * std.reshape({kFeatureDim}) + mean.reshape({kFeatureDim});
}

at::Tensor features_tensor(const std::vector<float>& data, int64_t windows, int64_t frames) {
  if (static_cast<int64_t>(data.size()) != windows * frames * kFeatureDim) {
    throw std::invalid_argument("features_tensor: " + std::to_string(data.size()) + " floats is not " +
                                std::to_string(windows) + " x " + std::to_string(frames) + " x 263");
  }
  return torch::from_blob(const_cast<float*>(data.data()), {windows, frames, kFeatureDim}, torch::kFloat).clone();
}

at::Tensor vector_tensor(const float* data, int64_t n) {
  return torch::from_blob(const_cast<float*>(data), {n}, torch::kFloat).clone();
}

at::Tensor reconstruct(VqvaeImpl& model, const at::Tensor& features, int64_t batch) {
  TORCH_CHECK(batch > 0, "reconstruct: batch must be positive");
  const bool was_training = model.is_training();
  model.eval();
  std::vector<at::Tensor> out;
  {
    c10::InferenceMode guard;
    for (int64_t s = 0; s < features.size(0); s += batch) {
      const auto n = std::min(batch, features.size(0) - s);
      out.push_back(model.forward(features.narrow(0, s, n)).recon.contiguous());
    }
  }
  model.train(was_training);
  if (out.empty()) return torch::empty_like(features);
  return torch::cat(out);  // concatenated outside InferenceMode: an ordinary tensor
}

at::Tensor features_to_joints(const at::Tensor& normalised, const at::Tensor& mean, const at::Tensor& std) {
  return recover_from_ric(denormalise_features(normalised, mean, std));
}

}  // namespace ego4o::model
