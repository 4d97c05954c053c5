// Building blocks of the VQ-VAE: dilated residual stack, conv encoder/decoder, EMA-reset quantiser (libtorch).
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/pimpl.h>

#include <vector>

namespace ego4o::model {

// Pre-activation residual block (vqvae.md §1): y = x + Conv_k1(ReLU(Conv_k3,dil(ReLU(x)))); no norm layer.
// `dropout` > 0 drops the branch's outputs in training mode before the sum (MoMask's placement).
class ResBlockImpl : public torch::nn::Module {
 public:
  ResBlockImpl(int64_t width, int64_t dilation, double dropout = 0.0);
  at::Tensor forward(const at::Tensor& x);

 private:
  torch::nn::Conv1d conv1_{nullptr}, conv2_{nullptr};
  double dropout_ = 0.0;
};
TORCH_MODULE(ResBlock);

// `depth` blocks with dilations growth^(depth-1), ..., growth, 1 (9, 3, 1: reverse_dilation in both
// encoder and decoder, vqvae.md §1).
class Resnet1DImpl : public torch::nn::Module {
 public:
  Resnet1DImpl(int64_t width, int64_t depth, int64_t growth, double dropout = 0.0);
  at::Tensor forward(at::Tensor x);
  const std::vector<int64_t>& dilations() const { return dilations_; }

 private:
  std::vector<ResBlock> blocks_;
  std::vector<int64_t> dilations_;
};
TORCH_MODULE(Resnet1D);

// Conv1d(in, width, k3) + ReLU -> down_t x [Conv1d k4 s2 p1, Resnet1D] -> Conv1d(width, out, k3).
// [B, in, T] -> [B, out, T / 2^down_t] (ego4o-code.md §1, seed §6.1.1).
class EncoderImpl : public torch::nn::Module {
 public:
  EncoderImpl(int64_t in_channels, int64_t width, int64_t out_channels, int64_t down_t, int64_t depth, int64_t growth,
              double dropout = 0.0);
  at::Tensor forward(const at::Tensor& x);

 private:
  torch::nn::Conv1d in_conv_{nullptr}, out_conv_{nullptr};
  std::vector<torch::nn::Conv1d> down_convs_;
  std::vector<Resnet1D> res_;
};
TORCH_MODULE(Encoder);

// Conv1d(in, width, k3) + ReLU -> down_t x [Resnet1D, nearest x2, Conv1d k3] -> Conv1d k3, ReLU,
// Conv1d(width, out, k3). [B, in, T'] -> [B, out, T' * 2^down_t].
class DecoderImpl : public torch::nn::Module {
 public:
  DecoderImpl(int64_t in_channels, int64_t width, int64_t out_channels, int64_t down_t, int64_t depth, int64_t growth,
              double dropout = 0.0);
  at::Tensor forward(const at::Tensor& x);

 private:
  torch::nn::Conv1d in_conv_{nullptr}, mid_conv_{nullptr}, out_conv_{nullptr};
  std::vector<Resnet1D> res_;
  std::vector<torch::nn::Conv1d> up_convs_;
};
TORCH_MODULE(Decoder);

struct QuantizeResult {
  at::Tensor quantised;   // [B, d, T'] straight-through: forward = codes, gradient = identity to z
  at::Tensor indices;     // [B, T'] int64
  at::Tensor commit;      // scalar MSE(z, sg(q))
  at::Tensor perplexity;  // scalar, no gradient
};

// T2M-GPT's QuantizeEMAReset (vqvae.md §2): codebook initialised from the first training batch, EMA of
// per-code sums and counts (mu), codes whose EMA count is < 1 re-seeded each step from the current
// batch's encodings; no gradient reaches the codebook. Buffers (saved with the module): codebook [K, d],
// code_sum [K, d], code_count [K], initialised (int64 scalar, 0/1).
class QuantizerEMAResetImpl : public torch::nn::Module {
 public:
  QuantizerEMAResetImpl(int64_t codebook_size, int64_t code_dim, double decay);

  // z [B, d, T']. In training mode initialises (first call) and updates the codebook after choosing codes.
  QuantizeResult forward(const at::Tensor& z);

  at::Tensor nearest(const at::Tensor& x) const;       // x [N, d] -> [N] int64, squared-L2 argmin
  at::Tensor dequantize(const at::Tensor& idx) const;  // any shape S -> S x d
  // The two halves of a training step, public for tests and tools. x [N, d], idx [N].
  void init_codebook(const at::Tensor& x);
  at::Tensor update_codebook(const at::Tensor& x, const at::Tensor& idx);  // returns batch perplexity

  bool initialised() const;
  double usage() const;  // fraction of codes with EMA count >= 1
  int64_t codebook_size() const { return codebook_size_; }
  int64_t code_dim() const { return code_dim_; }
  double decay() const { return decay_; }
  const at::Tensor& codebook() const { return codebook_; }
  const at::Tensor& code_sum() const { return code_sum_; }
  const at::Tensor& code_count() const { return code_count_; }

 private:
  at::Tensor tile(const at::Tensor& x) const;  // >= K rows: repeats plus noise (std 0.01/sqrt(d)) when short

  int64_t codebook_size_, code_dim_;
  double decay_;
  at::Tensor codebook_, code_sum_, code_count_, initialised_;
};
TORCH_MODULE(QuantizerEMAReset);

// exp(-sum p log(p + 1e-7)) of a code histogram (vqvae.md §2).
at::Tensor code_perplexity(const at::Tensor& counts);

}  // namespace ego4o::model
