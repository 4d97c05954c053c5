// `ego4o eval recon|capture`: accuracy of a VQ-VAE's reconstruction or of a capture model per IMU setup.
#include <torch/torch.h>

#include <fstream>
#include <iostream>
#include <memory>

#include "daemon/commands.h"
#include "pipeline/capture/capture_eval.h"
#include "pipeline/capture/capture_model.h"
#include "pipeline/capture/imu_setups.h"
#include "pipeline/dataset/dataset.h"
#include "pipeline/model/threads.h"
#include "pipeline/model/vqvae.h"
#include "pipeline/model/vqvae_io.h"

namespace ego4o::daemon {

namespace {

struct EvalArgs {
  std::string model, data, json, dump, split = "val", setups = "all", noise = "off", decoding = "argmax";
  int64_t max_windows = 0;
  int64_t batch = 32;
  int threads = 1;              // measured fastest on the shared 2-core machine (docs/PERFORMANCE.md)
  bool continuous = false;      // recon: bypass the quantiser
  bool refine = false;          // capture: refine the encoder's latents against the IMUs (refine.h)
  bool mirror = false;          // capture: average with the mirrored window's prediction
  double code_temperature = 0;  // capture: 0 = not given (the model's own); else replaces it
  refine::RefineConfig refine_cfg;
};

const dataset::Split& pick_split(const dataset::Dataset& d, const std::string& name) {
  return name == "train" ? d.train : d.val;
}

void write_json(const std::string& path, const nlohmann::json& j) {
  if (path.empty()) return;
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot write");
  out << j.dump(2) << "\n";
  std::cout << "wrote " << path << "\n";
}

int run_recon(const EvalArgs& a) {
  model::set_compute_threads(a.threads);
  const auto vq = model::load_vqvae(capture::find_vqvae_dir(a.model));
  const auto d = dataset::load_dataset(a.data);
  capture::ReconEvalOptions opt;
  opt.max_windows = a.max_windows;
  opt.dump_dir = a.dump;
  opt.continuous_latents = a.continuous;
  const auto rep =
      capture::evaluate_reconstruction(*vq.model, vq.mean, vq.std, pick_split(d, a.split), d.descriptions, d.fps, opt);
  std::cout << rep.to_markdown();
  write_json(a.json, rep.to_json());
  return 0;
}

int run_capture(const EvalArgs& a) {
  model::set_compute_threads(a.threads);
  if (a.refine) a.refine_cfg.validate();  // before anything is loaded
  auto m = capture::load_capture_model(a.model);
  if (a.refine && m->kind != capture::CaptureKind::kEncoder) {  // before the dataset is read
    throw std::invalid_argument(a.model + ": --refine needs an encoder model (it optimises the VQ-VAE latent)");
  }
  if (a.code_temperature > 0) {
    if (m->kind != capture::CaptureKind::kEncoder) {
      throw std::invalid_argument(a.model + ": --code-temperature needs an encoder model (a baseline has no codes)");
    }
    m->code_temperature = a.code_temperature;
  }
  const auto d = dataset::load_dataset(a.data);
  capture::CaptureEvalOptions opt;
  opt.setups = a.setups == "all" ? capture::training_setups() : capture::parse_setups(a.setups);
  opt.noisy = a.noise == "on";
  opt.max_windows = a.max_windows;
  opt.dump_dir = a.dump;
  opt.log_progress = true;
  opt.batch = a.batch;
  opt.decoding = capture::parse_code_decoding(a.decoding);
  if (a.refine) opt.refine = a.refine_cfg;
  opt.mirror = a.mirror;
  const auto rep = capture::evaluate_capture(*m, pick_split(d, a.split), d.fps, opt);
  std::cout << rep.to_markdown();
  write_json(a.json, rep.to_json());
  return 0;
}

void common_options(CLI::App* c, EvalArgs& a) {
  c->add_option("--model", a.model, "Model directory")->required()->check(CLI::ExistingDirectory);
  c->add_option("--data", a.data, "Dataset folder")->required()->check(CLI::ExistingDirectory);
  c->add_option("--split", a.split, "Which split to evaluate")->check(CLI::IsMember({"val", "train"}));
  c->add_option("--json", a.json, "Also write the report as JSON to this file");
  c->add_option("--dump", a.dump, "Write ground-truth and predicted joints per window to this folder");
  c->add_option("--max-windows", a.max_windows, "Evaluate an evenly spaced subset of this many windows");
  c->add_option("--threads", a.threads, "Torch intra-op threads")->check(CLI::Range(1, 64));
}

}  // namespace

void add_eval_command(CLI::App& app, int& rc) {
  auto* ev = app.add_subcommand("eval", "Evaluate a model on a built dataset (MPJPE, PA-MPJPE, jitter)");
  ev->require_subcommand(1);
  auto args = std::make_shared<EvalArgs>();
  auto* recon = ev->add_subcommand("recon", "VQ-VAE reconstruction accuracy, overall and per description");
  common_options(recon, *args);
  recon->add_flag(
      "--continuous", args->continuous,
      "Diagnostic: decode the continuous latents, bypassing the quantiser (the codebook's share of the error)");
  recon->callback([args, &rc] { rc = run_recon(*args); });
  auto* cap = ev->add_subcommand("capture", "Capture accuracy per IMU setup (the seed's Table 5 layout)");
  common_options(cap, *args);
  cap->add_option("--setups", args->setups, "all (24 + all five), or a list such as H,LW+RW,all");
  cap->add_option("--noise", args->noise, "Evaluate on the noise-augmented IMUs")->check(CLI::IsMember({"on", "off"}));
  cap->add_option("--decoding", args->decoding,
                  "Encoder codes: argmax (ego4o's deterministic choice), sample (the code release's), or expected "
                  "(softmax mean)")
      ->check(CLI::IsMember({"argmax", "sample", "expected"}));
  auto* refine = cap->add_flag("--refine", args->refine,
                               "Refine the encoder's latents against the active IMUs with L-BFGS before decoding "
                               "(seed 6.2.3; docs/RESULTS.md)");
  // Every refinement setting needs --refine: without it, it would silently do nothing.
  auto refine_option = [&](const char* name, auto& value, const char* help, const CLI::Validator& check) {
    cap->add_option(name, value, help)->check(check)->needs(refine)->capture_default_str();
  };
  refine_option("--refine-iters", args->refine_cfg.max_iters,
                "L-BFGS iterations at most per batch of windows (the paper's offline bound is 1000)",
                CLI::PositiveNumber);
  refine_option("--refine-acc-weight", args->refine_cfg.lambda_acc, "Weight of the acceleration term (lambda_a)",
                CLI::NonNegativeNumber);
  refine_option("--refine-ori-weight", args->refine_cfg.lambda_ori, "Weight of the orientation term (lambda_r)",
                CLI::NonNegativeNumber);
  refine_option("--refine-facing-weight", args->refine_cfg.lambda_facing,
                "Weight of the facing term: the hip line against the pocket sensors and, where no pocket sensor is "
                "worn, the shoulder line against the head sensor, in the horizontal plane (not in the seed's Eq. 2; "
                "0 is its energy; refine.h)",
                CLI::NonNegativeNumber);
  refine_option("--refine-smooth-weight", args->refine_cfg.lambda_smooth,
                "Weight of the penalty on the frame-to-frame roughness of the change the refinement makes (not in "
                "the seed's Eq. 2; 0 is its energy; refine.h)",
                CLI::NonNegativeNumber);
  refine_option("--refine-history", args->refine_cfg.history, "L-BFGS history size", CLI::PositiveNumber);
  cap->add_option("--code-temperature", args->code_temperature,
                  "Divide the encoder's logits by this before expected or sample decoding (default: the model's "
                  "own, its encoder config's code_temperature)")
      ->check(CLI::Range(capture::kMinCodeTemperature, capture::kMaxCodeTemperature))
      ->default_str("the model's");  // not the 0 that stands for "not given"
  cap->add_flag("--mirror", args->mirror,
                "Also predict each window's left/right mirror and average its joints, mirrored back, with the direct "
                "prediction (test-time mirror averaging, either model kind; twice the compute; docs/RESULTS.md)");
  cap->add_option("--batch", args->batch, "Windows per forward pass (and per L-BFGS run with --refine)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cap->callback([args, &rc] {
    // A setting that would silently change nothing is a usage error, as a refinement setting without --refine.
    if (args->code_temperature > 0 && args->decoding == "argmax") {
      throw CLI::ValidationError("--code-temperature",
                                 "argmax decoding does not depend on it (it applies to an encoder's --decoding "
                                 "expected or sample)");
    }
    rc = run_capture(*args);
  });
}

}  // namespace ego4o::daemon
