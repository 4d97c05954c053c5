// The IMUPoser network retrained on our data as the peer baseline: 60-d IMU frames -> normalised 263-d features
// (libtorch).
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/dropout.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/rnn.h>
#include <torch/nn/pimpl.h>

#include "pipeline/capture/capture_config.h"

namespace ego4o::capture {

// imu-synthesis.md §3 (IMUPoser, after TransPose's RNN): Dropout(0.2) on the input, Linear(60, 512) + ReLU,
// a 2-layer bidirectional LSTM of width 512, Linear(1024, out). (Module names avoid Python keywords such as
// "in": the torch archive stores them as TorchScript attributes.)
//
// Output: the 263-d HumanML3D features (normalised), not IMUPoser's 24 x 6D local rotations. The features
// hold the same information as per-joint positions (their ric block is the root-relative joint positions in
// the heading frame, beside the root trajectory, rotations and velocities), and recover_from_ric turns them
// into the 22 global joints exactly as it does for the VQ-VAE decoder's output, so both models are scored by
// one metric path, the baseline has no SMPL mesh or FK of its own to get wrong, and the only difference
// between the two is the model.
class ImuPoserBaselineImpl : public torch::nn::Module {
 public:
  explicit ImuPoserBaselineImpl(const BaselineConfig& cfg, int64_t output_dim = 263);

  // inputs [B, T, 60] (build_baseline_inputs) -> [B, T, output_dim] normalised features.
  at::Tensor forward(const at::Tensor& inputs);

  const BaselineConfig& config() const { return cfg_; }
  int64_t parameter_count() const;

 private:
  BaselineConfig cfg_;
  torch::nn::Dropout input_dropout_{nullptr};
  torch::nn::Linear in_{nullptr}, out_{nullptr};
  torch::nn::LSTM lstm_{nullptr};
};
TORCH_MODULE(ImuPoserBaseline);

}  // namespace ego4o::capture
