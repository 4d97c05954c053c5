// Tiny in-memory fixtures for the capture tests: a small part VQ-VAE and a synthetic dataset (no data on disk).
#pragma once

#include <torch/torch.h>

#include "pipeline/capture/capture_model.h"
#include "pipeline/dataset/dataset.h"
#include "pipeline/model/recover.h"
#include "pipeline/model/vqvae.h"
#include "pipeline/model/vqvae_io.h"

namespace ego4o::test {

inline model::VqvaeConfig tiny_vqvae_config() {
  model::VqvaeConfig c;
  c.name = "tiny";
  c.width = 32;
  c.code_dim = 8;
  c.codebook_size = 16;
  c.depth = 1;
  return c;
}

// Raw features [n, t, 263]: small smooth-ish random motion (recover_from_ric is defined for any values).
inline at::Tensor synthetic_features(int64_t n, int64_t t, uint64_t seed) {
  auto gen = at::detail::createCPUGenerator(seed);
  auto f = 0.2 * torch::randn({n, t, 263}, gen);
  f.select(2, 0).mul_(0.1);  // root yaw rate
  f.select(2, 3).add_(0.9);  // root height
  return f;
}

inline void fill_split(dataset::Split& s, const at::Tensor& raw, uint64_t seed, bool noisy) {
  auto gen = at::detail::createCPUGenerator(seed);
  const int64_t n = raw.size(0), t = raw.size(1);
  s.windows = n;
  s.frames = static_cast<int>(t);
  const auto joints = model::recover_from_ric(raw).contiguous();
  const auto imu = torch::randn({n, t, 5, 12}, gen).contiguous();
  auto vec = [](const at::Tensor& x) {
    const auto c = x.contiguous();
    return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  };
  s.features = vec(raw);
  s.joints = vec(joints);
  s.imu = vec(imu);
  if (noisy) s.imu_noisy = vec(imu + 0.05 * torch::randn(imu.sizes(), gen));
  s.description_id.assign(static_cast<size_t>(n), 0);
  for (int64_t i = 0; i < n; ++i) s.description_id[static_cast<size_t>(i)] = static_cast<int>(i % 2);
  s.clip_id.assign(static_cast<size_t>(n), 0);
  s.subject.assign(static_cast<size_t>(n), "synthetic");
  s.start.assign(static_cast<size_t>(n), 0);
  s.mirrored.assign(static_cast<size_t>(n), false);
}

// mean 0 / std 1, so raw = normalised.
inline dataset::Dataset synthetic_dataset(int64_t train_windows, int64_t val_windows, int64_t frames,
                                          bool noisy = true) {
  dataset::Dataset d;
  d.dir = "<synthetic>";
  d.fps = 30.0;
  d.window = static_cast<int>(frames) + 2;
  d.mean.fill(0.f);
  d.std.fill(1.f);
  d.descriptions = {"walking", "waving"};
  d.texts = {"", ""};
  d.manifest_sha256 = "synthetic";
  fill_split(d.train, synthetic_features(train_windows, frames, 11), 12, noisy);
  if (val_windows > 0) fill_split(d.val, synthetic_features(val_windows, frames, 13), 14, noisy);
  return d;
}

// A train-only dataset for --extra-data: windows of another length, of a subject no synthetic_dataset validates on.
inline dataset::Dataset synthetic_extra_dataset(int64_t train_windows, int64_t frames, bool noisy = true) {
  auto d = synthetic_dataset(train_windows, 0, frames, noisy);
  d.dir = "<synthetic-extra>";
  d.train.subject.assign(static_cast<size_t>(train_windows), "another-subject");
  return d;
}

// A tiny part VQ-VAE whose codebooks are initialised from `features` (normalised), in eval mode.
inline model::LoadedVqvae tiny_vqvae(const at::Tensor& features, uint64_t seed = 5) {
  torch::manual_seed(seed);
  model::LoadedVqvae v;
  v.config = tiny_vqvae_config();
  v.model = model::make_vqvae(v.config);
  v.model->train();
  {
    torch::NoGradGuard ng;
    v.model->forward(features);
  }
  v.model->eval();
  v.mean = torch::zeros({263});
  v.std = torch::ones({263});
  return v;
}

// An untrained tiny encoder (4 token steps) in a capture model over `vq` (its mean/std), for evaluation paths.
inline capture::CaptureModel tiny_encoder_model(const model::LoadedVqvae& vq) {
  capture::EncoderConfig c;
  c.d_model = 32;
  c.layers1 = 1;
  c.ffn1 = 32;
  c.width2 = 16;
  c.layers2 = 1;
  c.ffn2 = 32;
  c.max_token_steps = 4;
  capture::CaptureModel m;
  m.kind = capture::CaptureKind::kEncoder;
  m.encoder_config = c;
  m.encoder = capture::MultiModalEncoder(c, vq.model->codebook_size());
  m.vqvae = vq.model;
  m.mean = vq.mean;
  m.std = vq.std;
  return m;
}

inline at::Tensor features_of(const dataset::Split& s) {
  return torch::from_blob(const_cast<float*>(s.features.data()), {s.windows, s.frames, 263}, torch::kFloat).clone();
}

}  // namespace ego4o::test
