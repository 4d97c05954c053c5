// Training and validation of a VQ-VAE on normalised feature windows (Adam, checkpoints, resume, train.log).
#pragma once

#include <atomic>

#include <ATen/core/Tensor.h>

#include <memory>
#include <string>
#include <vector>

#include "pipeline/model/vqvae_config.h"

namespace ego4o::model {

class VqvaeImpl;
struct LoadedVqvae;  // vqvae_io.h

struct VqvaeTrainOptions {
  std::string out_dir;                  // the model directory; checkpoints go to out_dir/checkpoint
  bool resume = false;                  // continue from out_dir/checkpoint when it exists
  std::string dataset_manifest_sha256;  // provenance, copied into model.json
  std::string dataset_dir;              // provenance
  int stop_at_step = 0;                 // > 0: checkpoint and return unfinished once this step is reached
  // Set (from a signal handler, say) to checkpoint and return unfinished after the current step, as
  // stop_at_step does; not owned.
  const std::atomic<bool>* stop_requested = nullptr;
  bool keep_checkpoint = false;  // keep out_dir/checkpoint after a finished run
  bool console = true;           // progress lines on stdout too (always in out_dir/train.log)
  // A trained model of the same architecture whose weights (and EMA codebooks) start this run, as the
  // Ego4o code starts from the TLControl VQ-VAE; the optimiser starts fresh. Its weights are ignored when
  // resuming (the checkpoint has them), its provenance is kept. The caller loads it once: its mean/std are
  // also what the training windows must be normalised with.
  const LoadedVqvae* init = nullptr;
};

struct VqvaeValMetrics {
  double recon_mse = 0;  // normalised features, mean over elements
  double commit = 0;     // sum over parts
  double mpjpe_mm = 0;   // root-relative per frame, 22 joints, pooled over frames (conventions.md "Metrics")
  int64_t windows = 0;
};

struct VqvaeTrainResult {
  std::shared_ptr<VqvaeImpl> model;  // in eval mode
  int step = 0;                      // optimiser steps done
  bool finished = false;             // false when stopped at stop_at_step
  double seconds = 0;                // this call's wall time
  double steps_per_s = 0;            // this call's steps / seconds
  std::vector<double> loss;          // total loss of every step of this call
  VqvaeValMetrics val;               // the last validation (empty without val windows)
};

// Trains cfg's model on `train` [N, T, 263] normalised features (T is cut to a multiple of 4); `val` may be
// empty. mean/std [263] de-normalise for the joint loss and the MPJPE. loss = recon MSE + beta * commit
// (+ joint_loss_weight * MSE of root-relative joints). Deterministic for a seed and thread count: batches
// come from a per-epoch shuffle of the windows (own RNG) and the torch RNG is seeded; a checkpoint holds
// weights, optimiser, step, sampler and torch RNG state, so a resumed run gives the uninterrupted run's
// weights. On finishing writes the model directory (vqvae_io.h) with its provenance.
VqvaeTrainResult train_vqvae(const VqvaeConfig& cfg, const at::Tensor& train, const at::Tensor& val,
                             const at::Tensor& mean, const at::Tensor& std, const VqvaeTrainOptions& options);

// Validation in eval mode without gradients (codebooks untouched).
VqvaeValMetrics evaluate_vqvae(VqvaeImpl& model, const at::Tensor& val, const at::Tensor& mean, const at::Tensor& std,
                               int64_t batch = 64, int64_t max_windows = 0);

}  // namespace ego4o::model
