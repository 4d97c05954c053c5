// The multi-modal encoder module, Gumbel straight-through and code -> latent selection (ego4o-code.md §2).
#include "pipeline/capture/encoder.h"

#include <torch/torch.h>

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "pipeline/capture/inputs.h"
#include "pipeline/core/imu_location.h"
#include "pipeline/model/vqvae.h"

namespace ego4o::capture {

namespace nn = torch::nn;

namespace {

nn::TransformerEncoder make_stack(int64_t d, int64_t heads, int64_t ffn, double dropout, int64_t layers) {
  // libtorch 1.13's layer is post-LN and sequence-first [S, B, E]; ReLU is set explicitly (the default too).
  auto layer =
      nn::TransformerEncoderLayerOptions(d, heads).dim_feedforward(ffn).dropout(dropout).activation(torch::kReLU);
  return nn::TransformerEncoder(nn::TransformerEncoderOptions(layer, layers));
}

}  // namespace

at::Tensor sinusoidal_table(int64_t positions, int64_t dim) {
  auto pe = torch::zeros({positions, dim}, torch::kFloat);
  const auto pos = torch::arange(positions, torch::kFloat).unsqueeze(1);
  const auto div =
      torch::exp(torch::arange(0, dim, 2, torch::kFloat) * (-std::log(10000.0) / static_cast<double>(dim)));
  pe.index_put_({torch::indexing::Slice(), torch::indexing::Slice(0, torch::indexing::None, 2)}, torch::sin(pos * div));
  const int64_t odd = dim / 2;  // cos channels: 1, 3, ... (dim odd: one fewer than the sin channels)
  pe.index_put_({torch::indexing::Slice(), torch::indexing::Slice(1, torch::indexing::None, 2)},
                torch::cos(pos * div.narrow(0, 0, odd)));
  return pe;
}

MultiModalEncoderImpl::MultiModalEncoderImpl(const EncoderConfig& cfg, int64_t codebook_size)
    : cfg_(cfg), codebook_size_(codebook_size) {
  if (codebook_size <= 0) throw std::invalid_argument("MultiModalEncoder: codebook size must be positive");
  if (cfg.d_model % cfg.heads != 0 || cfg.width2 % cfg.heads2 != 0 || cfg.layers1 <= 0) {
    throw std::invalid_argument("MultiModalEncoder: heads must divide the widths and layers1 must be > 0");
  }
  imu_proj_ = register_module("imu_proj", nn::Linear(kTokenValues, cfg.d_model));
  text_proj_ = register_module("text_proj", nn::Linear(cfg.text_dim, cfg.d_model));
  image_proj_ = register_module("image_proj", nn::Linear(cfg.image_dim, cfg.d_model));
  if (cfg.slot_embedding) {
    slot_embed_ = register_module("slot_embed", nn::Embedding(core::kNumSlots, cfg.d_model));
    // Start small so that the embedding begins as a perturbation of the code's model.
    torch::NoGradGuard ng;
    slot_embed_->weight.normal_(0.0, 0.02);
  }
  pos_dropout_ = register_module("pos_dropout", nn::Dropout(cfg.dropout));
  stack1_ = register_module("stack1", make_stack(cfg.d_model, cfg.heads, cfg.ffn1, cfg.dropout, cfg.layers1));
  down_ = register_module("down", nn::Linear(cfg.d_model, cfg.width2));
  if (cfg.layers2 > 0) {
    stack2_ = register_module("stack2", make_stack(cfg.width2, cfg.heads2, cfg.ffn2, cfg.dropout, cfg.layers2));
  }
  head_ = register_module("head", nn::Linear(cfg.width2, codebook_size));
  pe_ = sinusoidal_table(kLeadingTokens + core::kNumSlots * static_cast<int64_t>(cfg.max_token_steps), cfg.d_model);
}

at::Tensor MultiModalEncoderImpl::forward(const at::Tensor& tokens, const at::Tensor& text, const at::Tensor& image) {
  if (!tokens.defined() || tokens.dim() != 4 || tokens.size(2) != core::kNumSlots || tokens.size(3) != kTokenValues) {
    std::ostringstream s;
    s << "MultiModalEncoder: tokens must be [B, S, 6, 36], got "
      << (tokens.defined() ? tokens.sizes() : at::IntArrayRef{});
    throw std::invalid_argument(s.str());
  }
  const int64_t b = tokens.size(0), steps = tokens.size(1);
  if (steps <= 0 || steps > cfg_.max_token_steps) {
    throw std::invalid_argument("MultiModalEncoder: " + std::to_string(steps) + " token steps, the model takes 1.." +
                                std::to_string(cfg_.max_token_steps));
  }
  const int64_t d = cfg_.d_model, n_imu = steps * core::kNumSlots;
  auto x_imu = imu_proj_(tokens);  // [B, S, 6, d]
  if (slot_embed_) x_imu = x_imu + slot_embed_->weight;
  x_imu = x_imu.reshape({b, n_imu, d});

  auto side = [&](const at::Tensor& f, nn::Linear& proj, int64_t dim, const char* what) {
    if (!f.defined()) return proj(torch::zeros({b, dim}, tokens.options()));
    if (f.dim() != 2 || f.size(0) != b || f.size(1) != dim) {
      std::ostringstream s;
      s << "MultiModalEncoder: " << what << " feature must be [" << b << ", " << dim << "], got " << f.sizes();
      throw std::invalid_argument(s.str());
    }
    return proj(f);
  };
  const auto t = side(text, text_proj_, cfg_.text_dim, "text").unsqueeze(1);
  const auto im = side(image, image_proj_, cfg_.image_dim, "image").unsqueeze(1);

  auto x = torch::cat({t, im, x_imu}, 1);  // [B, L, d]
  const int64_t len = x.size(1);
  if (pe_.device() != x.device()) pe_ = pe_.to(x.device());
  x = pos_dropout_(x + pe_.narrow(0, 0, len));
  x = stack1_(x.transpose(0, 1));  // [L, B, d]
  x = down_(x);
  if (stack2_) x = stack2_(x);
  x = x.narrow(0, kLeadingTokens, n_imu).transpose(0, 1);  // [B, 6S, w2], slot-minor as the sequence
  return head_(x).reshape({b, steps, core::kNumSlots, codebook_size_}).permute({0, 2, 1, 3});
}

int64_t MultiModalEncoderImpl::parameter_count() const {
  int64_t n = 0;
  for (const auto& p : parameters()) n += p.numel();
  return n;
}

at::Tensor gumbel_softmax_hard(const at::Tensor& logits, double tau) {
  // As torch.nn.functional.gumbel_softmax(hard=True): g = -log(Exp(1)).
  const auto g = -torch::empty_like(logits).exponential_().log();
  const auto y_soft = torch::softmax((logits + g) / tau, -1);
  const auto index = y_soft.argmax(-1, /*keepdim=*/true);
  const auto y_hard = torch::zeros_like(logits).scatter_(-1, index, 1.0);
  return y_hard - y_soft.detach() + y_soft;
}

at::Tensor argmax_codes(const at::Tensor& logits) { return logits.argmax(-1); }

at::Tensor sampled_codes(const at::Tensor& logits) {
  torch::NoGradGuard ng;
  const auto g = -torch::empty_like(logits).exponential_().log();
  return (logits + g).argmax(-1);
}

at::Tensor codes_to_latents(const at::Tensor& weights, const model::VqvaeImpl& vqvae) {
  if (weights.dim() != 4 || weights.size(1) != vqvae.num_parts() || weights.size(3) != vqvae.codebook_size()) {
    std::ostringstream s;
    s << "codes_to_latents: weights must be [B, " << vqvae.num_parts() << ", S, " << vqvae.codebook_size() << "], got "
      << weights.sizes();
    throw std::invalid_argument(s.str());
  }
  std::vector<at::Tensor> parts;
  parts.reserve(static_cast<size_t>(vqvae.num_parts()));
  for (int p = 0; p < vqvae.num_parts(); ++p) {
    const auto cb = vqvae.codebook(p).detach().to(weights.dtype());            // [K, d]
    parts.push_back(torch::matmul(weights.select(1, p), cb).transpose(1, 2));  // [B, d, S]
  }
  return torch::cat(parts, 1);
}

}  // namespace ego4o::capture
