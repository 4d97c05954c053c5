// The part-aware and holistic VQ-VAE (libtorch modules): encode features to codes, decode codes or latents.
#pragma once

#include <torch/nn/module.h>

#include <memory>
#include <string>
#include <vector>

#include "pipeline/model/vqvae_config.h"

namespace ego4o::model {

class EncoderImpl;
class DecoderImpl;
class QuantizerEMAResetImpl;

// What one training/eval pass returns. Features are normalised HumanML3D rows, [B, T, 263].
struct VqvaeOutput {
  at::Tensor recon;       // [B, T, 263]
  at::Tensor indices;     // [B, P, T'] int64, T' = T / 4 (P = 6 parts, or 1 for the holistic model)
  at::Tensor commit;      // scalar: sum over parts of MSE(z, sg(q)) (vqvae.md §2)
  at::Tensor perplexity;  // [P] batch code perplexity per part (no gradient)
};

// Common to both kinds: P encoders (each over its feature subset) -> per-part window normalisation ->
// P EMA-reset codebooks -> one decoder over the P*d concatenated channels (ego4o-code.md §1).
// Latents are laid out part-major on the channel axis: channels [p*d, (p+1)*d) belong to part p.
class VqvaeImpl : public torch::nn::Module {
 public:
  // Builds the modules for cfg.mode; throws std::invalid_argument for inconsistent sizes.
  explicit VqvaeImpl(const VqvaeConfig& cfg);
  ~VqvaeImpl() override;

  // Training mode (module.train()) also initialises and EMA-updates the codebooks.
  VqvaeOutput forward(const at::Tensor& features);

  // Normalised continuous latents before quantisation, [B, P*d, T'].
  at::Tensor encode_latents(const at::Tensor& features);
  // Nearest-code indices, [B, P, T'] int64 (no codebook update, whatever the mode).
  at::Tensor encode(const at::Tensor& features);
  // Indices [B, P, T'] -> codebook vectors [B, P*d, T'].
  at::Tensor dequantize(const at::Tensor& indices) const;
  // Latents [B, P*d, T'] (codebook vectors, Gumbel mixtures or refined latents) -> features [B, T, 263].
  // Differentiable: the runtime refinement and the encoder's Gumbel path go through it.
  at::Tensor decode_latents(const at::Tensor& latents);
  at::Tensor decode_indices(const at::Tensor& indices);

  const VqvaeConfig& config() const { return cfg_; }
  int num_parts() const { return static_cast<int>(encoders_.size()); }
  int code_dim() const { return cfg_.code_dim; }
  int codebook_size() const { return cfg_.codebook_size; }
  int frames_per_code() const { return cfg_.frames_per_code(); }
  std::string kind() const;  // "vqvae-part" | "vqvae-holistic" (model.json)

  // Per part p: the feature indices its encoder reads and its quantiser.
  const std::vector<int>& part_indices(int p) const { return part_indices_.at(p); }
  QuantizerEMAResetImpl& quantizer(int p) const;
  EncoderImpl& encoder(int p) const;
  DecoderImpl& decoder() const;
  at::Tensor codebook(int p) const;  // [K, d] (a view of the buffer)
  // Per part, the fraction of codes whose EMA count is >= 1: the ones the dead-code reset leaves alone.
  std::vector<double> codebook_alive() const;

  int64_t parameter_count() const;

 private:
  at::Tensor part_latent(int p, const at::Tensor& features_bct);
  void check_features(const at::Tensor& features) const;

  VqvaeConfig cfg_;
  std::vector<std::vector<int>> part_indices_;
  std::vector<at::Tensor> part_index_tensors_;
  std::vector<std::shared_ptr<EncoderImpl>> encoders_;
  std::vector<std::shared_ptr<QuantizerEMAResetImpl>> quantizers_;
  std::shared_ptr<DecoderImpl> decoder_;
};

// The six-part model of the paper (cfg.mode must be kPart).
class PartVqvaeImpl : public VqvaeImpl {
 public:
  explicit PartVqvaeImpl(const VqvaeConfig& cfg);
};

// The "traditional" baseline (seed §10): one encoder over all 263 dims and one codebook. Its budget is
// set by its config; the shipped presets give it the part model's total latent width (6 x d channels)
// and total number of codes (6 x K), see configs/model/vqvae-holistic-*.yaml.
class HolisticVqvaeImpl : public VqvaeImpl {
 public:
  explicit HolisticVqvaeImpl(const VqvaeConfig& cfg);
};

using VqvaePtr = std::shared_ptr<VqvaeImpl>;

// PartVqvae or HolisticVqvae by cfg.mode.
VqvaePtr make_vqvae(const VqvaeConfig& cfg);

}  // namespace ego4o::model
