// The multi-modal encoder (IMU, text and image tokens -> per-part code logits) and its code/latent helpers (libtorch).
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/dropout.h>
#include <torch/nn/modules/embedding.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/transformercoder.h>
#include <torch/nn/pimpl.h>

#include "pipeline/capture/capture_config.h"

namespace ego4o::model {
class VqvaeImpl;
}

namespace ego4o::capture {

// ego4o-code.md §2: Linear(36, d) per IMU token (shared by the six slots), Linear(512, d) for the text and
// the image token, sinusoidal positions over the flattened sequence (text 0, image 1, slot s of step t at
// 2 + 6t + s) + dropout, [optional learned slot embedding], layers1 post-LN ReLU transformer layers at d,
// Linear(d, width2), layers2 layers at width2, and one Linear(width2, K) shared by every IMU position.
class MultiModalEncoderImpl : public torch::nn::Module {
 public:
  MultiModalEncoderImpl(const EncoderConfig& cfg, int64_t codebook_size);

  // tokens [B, S, 6, 36] (inputs.h); text [B, text_dim] and image [B, image_dim] CLIP features, undefined
  // = zeros (the token stays in the sequence, as the code keeps a dropped image's token, multiplied by 0).
  // Returns logits [B, 6, S, K] read at the IMU positions.
  at::Tensor forward(const at::Tensor& tokens, const at::Tensor& text = {}, const at::Tensor& image = {});

  const EncoderConfig& config() const { return cfg_; }
  int64_t codebook_size() const { return codebook_size_; }
  int64_t parameter_count() const;
  int64_t max_token_steps() const { return cfg_.max_token_steps; }

 private:
  EncoderConfig cfg_;
  int64_t codebook_size_;
  torch::nn::Linear imu_proj_{nullptr}, text_proj_{nullptr}, image_proj_{nullptr}, down_{nullptr}, head_{nullptr};
  torch::nn::Embedding slot_embed_{nullptr};
  torch::nn::Dropout pos_dropout_{nullptr};
  torch::nn::TransformerEncoder stack1_{nullptr}, stack2_{nullptr};
  at::Tensor pe_;  // [2 + 6 * max_token_steps, d] sinusoidal table (not a parameter, not saved)
};
TORCH_MODULE(MultiModalEncoder);

// Standard sinusoidal positional encoding [positions, dim]: sin on even, cos on odd channels.
at::Tensor sinusoidal_table(int64_t positions, int64_t dim);

// Hard Gumbel-softmax with the straight-through estimator: the forward value is the one-hot of
// argmax(logits + g), g ~ Gumbel(0, 1) from the default generator; the gradient is that of
// softmax((logits + g) / tau). [.., K] -> [.., K].
at::Tensor gumbel_softmax_hard(const at::Tensor& logits, double tau);

// Inference codes (conventions.md: argmax, so that live runs and replays agree) [B, P, S, K] -> [B, P, S].
at::Tensor argmax_codes(const at::Tensor& logits);
// The code release's inference (hard Gumbel = a sample from softmax(logits)), for comparison only.
at::Tensor sampled_codes(const at::Tensor& logits);

// Weights over each part's codebook [B, P, S, K] (one-hot, straight-through one-hot or probabilities) ->
// latents [B, P * d, S] laid out as the VQ-VAE's decoder expects (part-major channels). Differentiable in
// the weights; the codebooks are frozen buffers.
at::Tensor codes_to_latents(const at::Tensor& weights, const model::VqvaeImpl& vqvae);

}  // namespace ego4o::capture
