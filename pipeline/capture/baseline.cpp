// The IMUPoser baseline module (imu-synthesis.md §3).
#include "pipeline/capture/baseline.h"

#include <torch/torch.h>

#include <sstream>
#include <stdexcept>

namespace ego4o::capture {

namespace nn = torch::nn;

ImuPoserBaselineImpl::ImuPoserBaselineImpl(const BaselineConfig& cfg, int64_t output_dim) : cfg_(cfg) {
  input_dropout_ = register_module("input_dropout", nn::Dropout(cfg.input_dropout));
  in_ = register_module("input_linear", nn::Linear(cfg.input_dim, cfg.hidden));
  lstm_ = register_module("lstm", nn::LSTM(nn::LSTMOptions(cfg.hidden, cfg.hidden)
                                               .num_layers(cfg.layers)
                                               .bidirectional(cfg.bidirectional)
                                               .batch_first(true)));
  out_ = register_module("output_linear", nn::Linear(cfg.hidden * (cfg.bidirectional ? 2 : 1), output_dim));
}

at::Tensor ImuPoserBaselineImpl::forward(const at::Tensor& inputs) {
  if (!inputs.defined() || inputs.dim() != 3 || inputs.size(2) != cfg_.input_dim) {
    std::ostringstream s;
    s << "ImuPoserBaseline: inputs must be [B, T, " << cfg_.input_dim << "], got "
      << (inputs.defined() ? inputs.sizes() : at::IntArrayRef{});
    throw std::invalid_argument(s.str());
  }
  auto x = torch::relu(in_(input_dropout_(inputs)));
  x = std::get<0>(lstm_(x));
  return out_(x);
}

int64_t ImuPoserBaselineImpl::parameter_count() const {
  int64_t n = 0;
  for (const auto& p : parameters()) n += p.numel();
  return n;
}

}  // namespace ego4o::capture
