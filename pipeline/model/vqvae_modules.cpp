// VQ-VAE blocks, the EMA-reset quantiser and the part/holistic model (ego4o-code.md §1, vqvae.md §1-2).
#include "pipeline/model/vqvae_modules.h"

#include <torch/torch.h>

#include <cmath>
#include <stdexcept>

#include "pipeline/model/vqvae.h"
#include "pipeline/model/vqvae_parts.h"

namespace ego4o::model {

namespace nn = torch::nn;

namespace {
nn::Conv1d conv(int64_t in, int64_t out, int64_t k, int64_t stride = 1, int64_t pad = 1, int64_t dil = 1) {
  return nn::Conv1d(nn::Conv1dOptions(in, out, k).stride(stride).padding(pad).dilation(dil));
}
}  // namespace

// ---- blocks -------------------------------------------------------------------------------------

ResBlockImpl::ResBlockImpl(int64_t width, int64_t dilation, double dropout) : dropout_(dropout) {
  conv1_ = register_module("conv1", conv(width, width, 3, 1, dilation, dilation));
  conv2_ = register_module("conv2", conv(width, width, 1, 1, 0));
}

at::Tensor ResBlockImpl::forward(const at::Tensor& x) {
  const auto branch = conv2_->forward(torch::relu(conv1_->forward(torch::relu(x))));
  return x + (dropout_ > 0 ? torch::dropout(branch, dropout_, is_training()) : branch);
}

Resnet1DImpl::Resnet1DImpl(int64_t width, int64_t depth, int64_t growth, double dropout) {
  for (int64_t d = depth - 1; d >= 0; --d) {
    dilations_.push_back(static_cast<int64_t>(std::llround(std::pow(static_cast<double>(growth), d))));
  }
  for (size_t i = 0; i < dilations_.size(); ++i) {
    blocks_.push_back(register_module("block" + std::to_string(i), ResBlock(width, dilations_[i], dropout)));
  }
}

at::Tensor Resnet1DImpl::forward(at::Tensor x) {
  for (auto& b : blocks_) x = b->forward(x);
  return x;
}

EncoderImpl::EncoderImpl(int64_t in_channels, int64_t width, int64_t out_channels, int64_t down_t, int64_t depth,
                         int64_t growth, double dropout) {
  in_conv_ = register_module("in_conv", conv(in_channels, width, 3));
  for (int64_t i = 0; i < down_t; ++i) {
    down_convs_.push_back(register_module("down" + std::to_string(i), conv(width, width, 4, 2, 1)));
    res_.push_back(register_module("res" + std::to_string(i), Resnet1D(width, depth, growth, dropout)));
  }
  out_conv_ = register_module("out_conv", conv(width, out_channels, 3));
}

at::Tensor EncoderImpl::forward(const at::Tensor& x) {
  auto h = torch::relu(in_conv_->forward(x));
  for (size_t i = 0; i < down_convs_.size(); ++i) h = res_[i]->forward(down_convs_[i]->forward(h));
  return out_conv_->forward(h);  // no activation after the last conv (vqvae.md §1)
}

DecoderImpl::DecoderImpl(int64_t in_channels, int64_t width, int64_t out_channels, int64_t down_t, int64_t depth,
                         int64_t growth, double dropout) {
  in_conv_ = register_module("in_conv", conv(in_channels, width, 3));
  for (int64_t i = 0; i < down_t; ++i) {
    res_.push_back(register_module("res" + std::to_string(i), Resnet1D(width, depth, growth, dropout)));
    up_convs_.push_back(register_module("up" + std::to_string(i), conv(width, width, 3)));
  }
  mid_conv_ = register_module("mid_conv", conv(width, width, 3));
  out_conv_ = register_module("out_conv", conv(width, out_channels, 3));
}

at::Tensor DecoderImpl::forward(const at::Tensor& x) {
  auto h = torch::relu(in_conv_->forward(x));
  for (size_t i = 0; i < res_.size(); ++i) {
    h = res_[i]->forward(h);
    const std::vector<int64_t> size = {2 * h.size(2)};
    h = at::upsample_nearest1d(h, at::IntArrayRef(size), c10::optional<double>());  // nearest x2
    h = up_convs_[i]->forward(h);
  }
  return out_conv_->forward(torch::relu(mid_conv_->forward(h)));
}

// ---- quantiser ----------------------------------------------------------------------------------

at::Tensor code_perplexity(const at::Tensor& counts) {
  const auto p = counts.to(torch::kFloat) / counts.sum().clamp_min(1e-12);
  return torch::exp(-(p * torch::log(p + 1e-7)).sum());
}

QuantizerEMAResetImpl::QuantizerEMAResetImpl(int64_t codebook_size, int64_t code_dim, double decay)
    : codebook_size_(codebook_size), code_dim_(code_dim), decay_(decay) {
  if (codebook_size <= 0 || code_dim <= 0) throw std::invalid_argument("quantiser sizes must be positive");
  codebook_ = register_buffer("codebook", torch::zeros({codebook_size, code_dim}));
  code_sum_ = register_buffer("code_sum", torch::zeros({codebook_size, code_dim}));
  code_count_ = register_buffer("code_count", torch::zeros({codebook_size}));
  initialised_ = register_buffer("initialised", torch::zeros({}, torch::kLong));
}

bool QuantizerEMAResetImpl::initialised() const { return initialised_.item<int64_t>() != 0; }

double QuantizerEMAResetImpl::usage() const { return code_count_.ge(1.0).to(torch::kDouble).mean().item<double>(); }

at::Tensor QuantizerEMAResetImpl::tile(const at::Tensor& x) const {
  const int64_t n = x.size(0);
  if (n >= codebook_size_) return x;
  const int64_t repeats = (codebook_size_ + n - 1) / n;
  const double noise_std = 0.01 / std::sqrt(static_cast<double>(code_dim_));
  auto out = x.repeat({repeats, 1});
  return out + torch::randn_like(out) * noise_std;
}

void QuantizerEMAResetImpl::init_codebook(const at::Tensor& x) {
  torch::NoGradGuard no_grad;
  codebook_.copy_(tile(x).narrow(0, 0, codebook_size_));
  code_sum_.copy_(codebook_);
  code_count_.fill_(1.0);
  initialised_.fill_(1);
}

at::Tensor QuantizerEMAResetImpl::nearest(const at::Tensor& x) const {
  torch::NoGradGuard no_grad;
  TORCH_CHECK(x.dim() == 2 && x.size(1) == code_dim_, "nearest: expected [N, ", code_dim_, "], got ", x.sizes());
  // argmin_k |x - c_k|^2 = argmin_k (|c_k|^2 - 2 x.c_k); rows chunked to bound the N x K scratch.
  const auto c_sq = codebook_.pow(2).sum(1).unsqueeze(0);
  const int64_t n = x.size(0);
  const int64_t chunk = std::max<int64_t>(1, (int64_t{1} << 24) / codebook_size_);
  if (n <= chunk) return at::addmm(c_sq, x, codebook_.t(), 1.0, -2.0).argmin(1);
  std::vector<at::Tensor> parts;
  for (int64_t s = 0; s < n; s += chunk) {
    const auto xs = x.narrow(0, s, std::min(chunk, n - s));
    parts.push_back(at::addmm(c_sq, xs, codebook_.t(), 1.0, -2.0).argmin(1));
  }
  return torch::cat(parts);
}

at::Tensor QuantizerEMAResetImpl::dequantize(const at::Tensor& idx) const {
  auto sizes = idx.sizes().vec();
  sizes.push_back(code_dim_);
  return codebook_.index_select(0, idx.reshape({-1})).view(sizes);
}

at::Tensor QuantizerEMAResetImpl::update_codebook(const at::Tensor& x, const at::Tensor& idx) {
  torch::NoGradGuard no_grad;
  const auto counts = torch::bincount(idx, {}, codebook_size_).to(torch::kFloat);
  const auto sums = torch::zeros({codebook_size_, code_dim_}, x.options()).index_add_(0, idx, x);
  const auto code_rand = tile(x).narrow(0, 0, codebook_size_);
  const double mu = decay_;
  code_sum_.mul_(mu).add_(sums, 1.0 - mu);
  code_count_.mul_(mu).add_(counts, 1.0 - mu);
  // Dead codes (EMA count < 1) take the current batch's encodings (vqvae.md §2). torch::where rather than
  // the reference's multiply-by-mask: a code dead for ~9k steps has 0/0 here, which would poison the mask.
  const auto used = code_count_.ge(1.0).unsqueeze(1);
  codebook_.copy_(torch::where(used, code_sum_ / code_count_.unsqueeze(1), code_rand));
  return code_perplexity(counts);
}

QuantizeResult QuantizerEMAResetImpl::forward(const at::Tensor& z) {
  TORCH_CHECK(z.dim() == 3 && z.size(1) == code_dim_, "quantiser: expected [B, ", code_dim_, ", T'], got ", z.sizes());
  const int64_t b = z.size(0), t = z.size(2);
  const auto x = z.permute({0, 2, 1}).reshape({b * t, code_dim_});
  const auto x_sg = x.detach();
  if (is_training() && !initialised()) init_codebook(x_sg);
  const auto idx = nearest(x_sg);
  const auto xq = codebook_.index_select(0, idx);  // a copy: the update below changes the codebook in place
  at::Tensor perplexity;
  if (is_training()) {
    perplexity = update_codebook(x_sg, idx);
  } else {
    perplexity = code_perplexity(torch::bincount(idx, {}, codebook_size_));
  }
  QuantizeResult r;
  r.commit = torch::mse_loss(x, xq.detach());
  const auto st = x + (xq - x).detach();  // straight-through estimator
  r.quantised = st.view({b, t, code_dim_}).permute({0, 2, 1}).contiguous();
  r.indices = idx.view({b, t});
  r.perplexity = perplexity;
  return r;
}

// ---- the model ----------------------------------------------------------------------------------

VqvaeImpl::VqvaeImpl(const VqvaeConfig& cfg) : cfg_(cfg) {
  if (cfg.feature_dim != kFeatureDim) throw std::invalid_argument("VQ-VAE: feature_dim must be 263");
  std::vector<std::string> names;
  if (cfg.mode == VqvaeMode::kPart) {
    if (cfg.part_dims != part_dims()) throw std::invalid_argument("VQ-VAE: part_dims do not match the 6-part split");
    for (int p = 0; p < kNumParts; ++p) {
      part_indices_.push_back(part_feature_indices(p));
      names.emplace_back(kPartNames[p]);
    }
  } else {
    std::vector<int> all(kFeatureDim);
    for (int i = 0; i < kFeatureDim; ++i) all[i] = i;
    part_indices_.push_back(all);
    names.emplace_back("body");
  }
  for (size_t p = 0; p < part_indices_.size(); ++p) {
    std::vector<int64_t> idx(part_indices_[p].begin(), part_indices_[p].end());
    part_index_tensors_.push_back(torch::tensor(idx, torch::kLong));
    const auto in = static_cast<int64_t>(idx.size());
    encoders_.push_back(register_module(
        "encoder_" + names[p], std::make_shared<EncoderImpl>(in, cfg.width, cfg.code_dim, cfg.down_t, cfg.depth,
                                                             cfg.dilation_growth, cfg.train.dropout)));
    quantizers_.push_back(
        register_module("quantizer_" + names[p],
                        std::make_shared<QuantizerEMAResetImpl>(cfg.codebook_size, cfg.code_dim, cfg.ema_decay)));
  }
  decoder_ = register_module(
      "decoder", std::make_shared<DecoderImpl>(cfg.latent_channels(), cfg.width, kFeatureDim, cfg.down_t, cfg.depth,
                                               cfg.dilation_growth, cfg.train.dropout));
}

VqvaeImpl::~VqvaeImpl() = default;

std::string VqvaeImpl::kind() const { return cfg_.mode == VqvaeMode::kPart ? "vqvae-part" : "vqvae-holistic"; }

QuantizerEMAResetImpl& VqvaeImpl::quantizer(int p) const { return *quantizers_.at(p); }
EncoderImpl& VqvaeImpl::encoder(int p) const { return *encoders_.at(p); }
DecoderImpl& VqvaeImpl::decoder() const { return *decoder_; }
at::Tensor VqvaeImpl::codebook(int p) const { return quantizers_.at(p)->codebook(); }

std::vector<double> VqvaeImpl::codebook_alive() const {
  std::vector<double> u;
  for (const auto& q : quantizers_) u.push_back(q->usage());
  return u;
}

int64_t VqvaeImpl::parameter_count() const {
  int64_t n = 0;
  for (const auto& p : parameters()) n += p.numel();
  return n;
}

void VqvaeImpl::check_features(const at::Tensor& f) const {
  const int64_t unit = cfg_.frames_per_code();
  if (f.dim() != 3 || f.size(2) != kFeatureDim || f.size(1) <= 0 || f.size(1) % unit != 0) {
    std::ostringstream s;
    s << "VQ-VAE: features must be [B, T, 263] with T a positive multiple of " << unit << ", got " << f.sizes();
    throw std::invalid_argument(s.str());
  }
}

at::Tensor VqvaeImpl::part_latent(int p, const at::Tensor& x_bct) {
  const auto in = num_parts() == 1 ? x_bct : x_bct.index_select(1, part_index_tensors_[p]);
  auto z = encoders_[p]->forward(in);
  if (cfg_.latent_window_norm) {
    // One Frobenius norm over the whole d x T' window per sample (ego4o-code.md §1, vqvae.py l.83).
    z = z / z.flatten(1).norm(2, 1).clamp_min(1e-12).view({-1, 1, 1});
  }
  return z;
}

VqvaeOutput VqvaeImpl::forward(const at::Tensor& features) {
  check_features(features);
  const auto x = features.permute({0, 2, 1});
  std::vector<at::Tensor> q, idx, commit, ppl;
  for (int p = 0; p < num_parts(); ++p) {
    auto r = quantizers_[p]->forward(part_latent(p, x));
    q.push_back(r.quantised);
    idx.push_back(r.indices);
    commit.push_back(r.commit);
    ppl.push_back(r.perplexity);
  }
  VqvaeOutput out;
  out.recon = decoder_->forward(torch::cat(q, 1)).permute({0, 2, 1});
  out.indices = torch::stack(idx, 1);
  out.commit = torch::stack(commit).sum();
  out.perplexity = torch::stack(ppl).detach();
  return out;
}

at::Tensor VqvaeImpl::encode_latents(const at::Tensor& features) {
  check_features(features);
  const auto x = features.permute({0, 2, 1});
  std::vector<at::Tensor> z;
  for (int p = 0; p < num_parts(); ++p) z.push_back(part_latent(p, x));
  return torch::cat(z, 1);
}

at::Tensor VqvaeImpl::encode(const at::Tensor& features) {
  torch::NoGradGuard no_grad;
  const auto z = encode_latents(features);
  const int64_t b = z.size(0), t = z.size(2), d = cfg_.code_dim;
  std::vector<at::Tensor> idx;
  for (int p = 0; p < num_parts(); ++p) {
    const auto zp = z.narrow(1, p * d, d).permute({0, 2, 1}).reshape({b * t, d});
    idx.push_back(quantizers_[p]->nearest(zp).view({b, t}));
  }
  return torch::stack(idx, 1);
}

at::Tensor VqvaeImpl::dequantize(const at::Tensor& indices) const {
  TORCH_CHECK(indices.dim() == 3 && indices.size(1) == num_parts(), "dequantize: expected [B, ", num_parts(),
              ", T'], got ", indices.sizes());
  std::vector<at::Tensor> z;
  for (int p = 0; p < num_parts(); ++p) {
    z.push_back(quantizers_[p]->dequantize(indices.select(1, p)).permute({0, 2, 1}));  // [B, d, T']
  }
  return torch::cat(z, 1).contiguous();
}

at::Tensor VqvaeImpl::decode_latents(const at::Tensor& latents) {
  TORCH_CHECK(latents.dim() == 3 && latents.size(1) == cfg_.latent_channels(), "decode_latents: expected [B, ",
              cfg_.latent_channels(), ", T'], got ", latents.sizes());
  return decoder_->forward(latents).permute({0, 2, 1});
}

at::Tensor VqvaeImpl::decode_indices(const at::Tensor& indices) { return decode_latents(dequantize(indices)); }

PartVqvaeImpl::PartVqvaeImpl(const VqvaeConfig& cfg) : VqvaeImpl(cfg) {
  if (cfg.mode != VqvaeMode::kPart) throw std::invalid_argument("PartVqvae needs mode: part");
}

HolisticVqvaeImpl::HolisticVqvaeImpl(const VqvaeConfig& cfg) : VqvaeImpl(cfg) {
  if (cfg.mode != VqvaeMode::kHolistic) throw std::invalid_argument("HolisticVqvae needs mode: holistic");
}

VqvaePtr make_vqvae(const VqvaeConfig& cfg) {
  if (cfg.mode == VqvaeMode::kPart) return std::make_shared<PartVqvaeImpl>(cfg);
  return std::make_shared<HolisticVqvaeImpl>(cfg);
}

}  // namespace ego4o::model
