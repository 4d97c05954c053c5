// Training of the multi-modal encoder (against a frozen VQ-VAE) and of the IMUPoser baseline on a built dataset
// (libtorch).
#pragma once

#include <atomic>

#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipeline/capture/capture_config.h"

namespace ego4o::dataset {
struct Dataset;
}
namespace ego4o::model {
struct LoadedVqvae;
}

namespace ego4o::capture {

struct CaptureModel;

struct CaptureTrainOptions {
  std::string out_dir;   // the model directory (capture_model.h); checkpoints in out_dir/checkpoint
  bool resume = false;   // continue from out_dir/checkpoint when it exists
  int stop_at_step = 0;  // > 0: checkpoint and return unfinished once this step is reached
  // Set (from a signal handler, say) to checkpoint and return unfinished after the current step, as
  // stop_at_step does; not owned.
  const std::atomic<bool>* stop_requested = nullptr;
  bool keep_checkpoint = false;  // keep out_dir/checkpoint after a finished run
  bool console = true;           // progress lines on stdout too (always in out_dir/train.log)
  // More training windows: the train splits of these datasets join the main one's (their val splits are not
  // used). They may have another window length: each dataset is a pool of its own (a batch is one tensor),
  // and every step draws its batch from one pool with probability proportional to the pool's frames. Their
  // training subjects must not be among the main dataset's validation subjects. Not owned; they outlive the call.
  std::vector<const dataset::Dataset*> extra_train;
};

// Validation on the val split, each window under one setup of a fixed schedule (window w gets setup
// w mod n of the training setups), clean or noisy inputs as in training.
struct CaptureValMetrics {
  double ce = 0;             // encoder: cross-entropy of the logits vs the GT codes
  double code_accuracy = 0;  // encoder: argmax == GT code, over parts x steps
  double feature_mse = 0;    // normalised features of the prediction (argmax-decoded) vs GT
  double mpjpe_mm = 0;       // root-relative, 22 joints, recover_from_ric(prediction) vs the dataset's GT joints
  // encoder: the same with the softmax-weighted codebook mean at temperature 1 (the daemon's decoding at the
  // model's code_temperature, 1.25 for the cpu preset, is scored by `eval capture`)
  double mpjpe_expected_mm = 0;
  int64_t windows = 0;
};

struct CaptureTrainResult {
  std::shared_ptr<CaptureModel> model;  // in eval mode
  int step = 0;                         // optimiser steps done
  int total_steps = 0;
  bool finished = false;            // false when stopped at stop_at_step
  double seconds = 0;               // this call's wall time
  double steps_per_s = 0;           // this call's steps / seconds (validation excluded)
  std::vector<double> loss;         // total loss of every step of this call
  std::vector<int64_t> pool_steps;  // steps of this call drawn from each training pool (main, then extra)
  CaptureValMetrics val;            // the last validation (windows 0 without a val split); of the weight
                                    // average when the run keeps one
  int64_t ema_updates = 0;          // steps in the weight average the model holds (0: none)
  nlohmann::json history = nlohmann::json::array();  // every validation of the run, before a resume too
};

// Eq. 1 (ego4o-code.md §2): GT codes = vqvae.encode(normalised GT features), computed once; each sample's
// active set drawn uniformly from cfg.train.setups (25 by default); loss = CE + lambda * (feature MSE |
// joint error in mm) through a hard Gumbel-softmax straight into the frozen decoder; Adam. Features are
// normalised with the VQ-VAE's mean/std (those its decoder speaks). Deterministic for a seed and thread
// count; a checkpoint holds weights, optimiser, step, samplers and the torch RNG, so a resumed run gives
// the uninterrupted run's weights. Writes the model directory at the end (the VQ-VAE copied into it).
CaptureTrainResult train_encoder(const EncoderConfig& cfg, const model::LoadedVqvae& vqvae,
                                 const dataset::Dataset& data, const CaptureTrainOptions& options);

// The peer: same windows, subsets and sampler; loss = MSE of normalised features + joint_loss_weight * MSE of
// root-relative joints (m); normalised with the dataset's mean/std. Budget = cfg.train (steps x batch).
CaptureTrainResult train_baseline(const BaselineConfig& cfg, const dataset::Dataset& data,
                                  const CaptureTrainOptions& options);

}  // namespace ego4o::capture
