// `ego4o train vqvae|encoder|baseline`: train a model on a built dataset into a model directory.
#include <torch/torch.h>

#include <atomic>
#include <csignal>
#include <iostream>
#include <memory>
#include <optional>
#include <vector>

#include "daemon/commands.h"
#include "daemon/tensors.h"
#include "pipeline/capture/capture_config.h"
#include "pipeline/capture/capture_model.h"
#include "pipeline/capture/train_capture.h"
#include "pipeline/dataset/dataset.h"
#include "pipeline/model/vqvae.h"
#include "pipeline/model/vqvae_config.h"
#include "pipeline/model/vqvae_io.h"
#include "pipeline/model/vqvae_train.h"

namespace ego4o::daemon {

namespace {

// Ctrl-C or SIGTERM during training: the step finishes, a checkpoint is written and the command exits 128 +
// the signal (`--resume` continues). The handler puts the default action back, so a second one kills at once.
// A signal ignored at start (a job started with `&` from a script ignores SIGINT) stays ignored.
std::atomic<int> g_stop_signal{0};
std::atomic<bool> g_stop_training{false};

void on_stop_signal(int sig) {
  g_stop_signal.store(sig);
  g_stop_training.store(true);
  std::signal(sig, SIG_DFL);
}

class CheckpointOnSignal {
 public:
  CheckpointOnSignal() {
    for (int sig : {SIGINT, SIGTERM}) {
      if (std::signal(sig, on_stop_signal) == SIG_IGN) std::signal(sig, SIG_IGN);
    }
  }
  ~CheckpointOnSignal() {
    for (int sig : {SIGINT, SIGTERM}) {
      if (std::signal(sig, SIG_DFL) == SIG_IGN) std::signal(sig, SIG_IGN);
    }
  }
  CheckpointOnSignal(const CheckpointOnSignal&) = delete;
  CheckpointOnSignal& operator=(const CheckpointOnSignal&) = delete;

  // The exit status for a run stopped by a signal, or nullopt.
  static std::optional<int> stopped_by_signal(bool finished) {
    const int sig = g_stop_signal.load();
    if (finished || sig == 0) return std::nullopt;
    std::cout << "stopped by signal " << sig << "; the checkpoint is written, --resume continues\n";
    return 128 + sig;
  }
};

struct TrainArgs {
  std::string config, data, out, vqvae;
  std::string init;                     // vqvae: warm-start weights
  std::vector<std::string> extra_data;  // encoder, baseline: more training windows
  bool resume = false;
  int stop_at_step = 0;
  int threads = 0;
};

int run_train_vqvae(const TrainArgs& a) {
  model::VqvaeConfig cfg = model::load_vqvae_config(a.config);
  if (a.threads > 0) cfg.train.threads = a.threads;
  const dataset::Dataset d = dataset::load_dataset(a.data);
  std::cout << "dataset " << a.data << ": " << d.train.windows << " train, " << d.val.windows << " val windows of "
            << d.train.frames << " frames\n";
  auto [mean, std] = stats_tensors(d);
  std::optional<model::LoadedVqvae> init;
  if (!a.init.empty()) {
    // A warm start keeps the normalisation its weights were trained with.
    init = model::load_vqvae(a.init);
    mean = init->mean;
    std = init->std;
  }
  const at::Tensor train = normalized_features(d.train, mean, std);
  const at::Tensor val = normalized_features(d.val, mean, std);
  model::VqvaeTrainOptions opt;
  opt.out_dir = a.out;
  opt.resume = a.resume;
  opt.dataset_manifest_sha256 = d.manifest_sha256;
  opt.dataset_dir = a.data;
  opt.stop_at_step = a.stop_at_step;
  opt.init = init ? &*init : nullptr;
  opt.stop_requested = &g_stop_training;
  const CheckpointOnSignal on_signal;
  const auto r = model::train_vqvae(cfg, train, val, mean, std, opt);
  std::cout << (r.finished ? "finished" : "stopped") << " at step " << r.step << " (" << r.steps_per_s << " steps/s); ";
  if (r.val.windows > 0) {
    std::cout << "val recon MSE " << r.val.recon_mse << ", MPJPE " << r.val.mpjpe_mm << " mm\n";
  } else {  // stopped before the first validation, or no validation windows: no number is better than a 0
    std::cout << "not validated\n";
  }
  return CheckpointOnSignal::stopped_by_signal(r.finished).value_or(0);
}

int run_train_capture(const TrainArgs& a, bool baseline) {
  const dataset::Dataset d = dataset::load_dataset(a.data);
  std::cout << "dataset " << a.data << ": " << d.train.windows << " train, " << d.val.windows << " val windows\n";
  std::vector<dataset::Dataset> extra;
  extra.reserve(a.extra_data.size());
  for (const auto& dir : a.extra_data) {
    extra.push_back(dataset::load_dataset(dir));
    std::cout << "extra training data " << dir << ": " << extra.back().train.windows << " train windows of "
              << extra.back().train.frames << " frames\n";
  }
  capture::CaptureTrainOptions opt;
  opt.out_dir = a.out;
  opt.resume = a.resume;
  opt.stop_at_step = a.stop_at_step;
  opt.stop_requested = &g_stop_training;
  const CheckpointOnSignal on_signal;
  for (const auto& e : extra) opt.extra_train.push_back(&e);
  capture::CaptureTrainResult r;
  if (baseline) {
    auto cfg = capture::load_baseline_config(a.config);
    if (a.threads > 0) cfg.train.threads = a.threads;
    r = capture::train_baseline(cfg, d, opt);
  } else {
    auto cfg = capture::load_encoder_config(a.config);
    if (a.threads > 0) cfg.train.threads = a.threads;
    const model::LoadedVqvae vq = model::load_vqvae(capture::find_vqvae_dir(a.vqvae));
    r = capture::train_encoder(cfg, vq, d, opt);
  }
  std::cout << (r.finished ? "finished" : "stopped") << " at step " << r.step << "/" << r.total_steps << " ("
            << r.steps_per_s << " steps/s); ";
  if (r.val.windows > 0) {
    std::cout << "val MPJPE " << r.val.mpjpe_mm << " mm over " << r.val.windows << " windows\n";
  } else {
    std::cout << "not validated\n";
  }
  return CheckpointOnSignal::stopped_by_signal(r.finished).value_or(0);
}

}  // namespace

void add_train_command(CLI::App& app, int& rc) {
  auto* train = app.add_subcommand("train", "Train a model (vqvae, encoder, baseline) on a built dataset");
  train->require_subcommand(1);
  auto args = std::make_shared<TrainArgs>();
  auto* vq = train->add_subcommand("vqvae", "Train the part-aware (or holistic) VQ-VAE");
  vq->add_option("--config", args->config, "Model preset, e.g. configs/model/vqvae-cpu.yaml")
      ->required()
      ->check(CLI::ExistingFile);
  vq->add_option("--data", args->data, "Dataset folder (ego4o dataset build)")
      ->required()
      ->check(CLI::ExistingDirectory);
  vq->add_option("--out", args->out, "Model directory to write")->required();
  vq->add_flag("--resume", args->resume, "Continue from MODEL_DIR/checkpoint");
  vq->add_option("--stop-at-step", args->stop_at_step, "Checkpoint and stop at this step (resume later)");
  vq->add_option("--threads", args->threads, "Torch intra-op threads (default: the config's)");
  vq->add_option("--init", args->init, "Start from this trained model's weights and normalisation (same architecture)")
      ->check(CLI::ExistingDirectory);
  vq->callback([args, &rc] { rc = run_train_vqvae(*args); });

  auto* enc = train->add_subcommand("encoder", "Train the multi-modal encoder against a frozen VQ-VAE");
  enc->add_option("--config", args->config, "Encoder preset, e.g. configs/model/encoder-cpu.yaml")
      ->required()
      ->check(CLI::ExistingFile);
  enc->add_option("--vqvae", args->vqvae, "The VQ-VAE model directory whose codes and decoder are used")
      ->required()
      ->check(CLI::ExistingDirectory);
  enc->add_option("--data", args->data, "Dataset folder")->required()->check(CLI::ExistingDirectory);
  enc->add_option("--out", args->out, "Model directory to write (holds a copy of the VQ-VAE)")->required();
  enc->add_flag("--resume", args->resume, "Continue from MODEL_DIR/checkpoint");
  enc->add_option("--stop-at-step", args->stop_at_step, "Checkpoint and stop at this step (resume later)");
  enc->add_option("--threads", args->threads, "Torch intra-op threads (default: the config's)");
  enc->add_option("--extra-data", args->extra_data,
                  "More training windows from another dataset's train split, e.g. shorter windows (repeatable)")
      ->check(CLI::ExistingDirectory);
  enc->callback([args, &rc] { rc = run_train_capture(*args, false); });

  auto* base = train->add_subcommand("baseline", "Train the IMUPoser-style peer baseline (BiLSTM)");
  base->add_option("--config", args->config, "Baseline preset, e.g. configs/model/baseline-cpu.yaml")
      ->required()
      ->check(CLI::ExistingFile);
  base->add_option("--data", args->data, "Dataset folder")->required()->check(CLI::ExistingDirectory);
  base->add_option("--out", args->out, "Model directory to write")->required();
  base->add_flag("--resume", args->resume, "Continue from MODEL_DIR/checkpoint");
  base->add_option("--stop-at-step", args->stop_at_step, "Checkpoint and stop at this step (resume later)");
  base->add_option("--threads", args->threads, "Torch intra-op threads (default: the config's)");
  base->add_option("--extra-data", args->extra_data,
                   "More training windows from another dataset's train split, e.g. shorter windows (repeatable)")
      ->check(CLI::ExistingDirectory);
  base->callback([args, &rc] { rc = run_train_capture(*args, true); });
}

}  // namespace ego4o::daemon
