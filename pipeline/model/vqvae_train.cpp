// VQ-VAE training loop: batches, Adam, progress lines, validation, checkpoints and resume (ego4o-code.md §1).
#include "pipeline/model/vqvae_train.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pipeline/model/lr_schedule.h"
#include "pipeline/model/recover.h"
#include "pipeline/model/threads.h"
#include "pipeline/model/train_support.h"
#include "pipeline/model/vqvae.h"
#include "pipeline/model/vqvae_io.h"
#include "pipeline/model/vqvae_parts.h"

namespace ego4o::model {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

// The architecture part of a config (what must match to resume or load weights).
nlohmann::json architecture_json(const VqvaeConfig& cfg) {
  nlohmann::json j;
  vqvae_config_to_json(cfg, j);
  j.erase("train");
  j.erase("name");
  return j;
}

void check_windows(const at::Tensor& t, const char* what) {
  if (!t.defined() || t.numel() == 0) return;
  if (t.dim() != 3 || t.size(2) != kFeatureDim || t.scalar_type() != torch::kFloat) {
    std::ostringstream s;
    s << "train_vqvae: " << what << " must be float32 [N, T, 263], got " << t.sizes() << " " << t.scalar_type();
    throw std::invalid_argument(s.str());
  }
}

// Every parameter and buffer (EMA codebooks, counts) of `to` from the same-named tensor of `from`; a
// missing name or a different shape is an error naming it, since a partial copy would train silently worse.
void copy_weights(VqvaeImpl& from, VqvaeImpl& to, const std::string& from_dir) {
  torch::NoGradGuard ng;
  auto copy_all = [&](const torch::OrderedDict<std::string, at::Tensor>& src,
                      const torch::OrderedDict<std::string, at::Tensor>& dst, const char* what) {
    if (src.size() != dst.size()) {
      throw std::invalid_argument("--init " + from_dir + ": " + std::to_string(src.size()) + " " + what +
                                  ", the config has " + std::to_string(dst.size()) + " (a different architecture)");
    }
    for (const auto& kv : dst) {
      const at::Tensor* s = src.find(kv.key());
      if (s == nullptr || s->sizes() != kv.value().sizes()) {
        throw std::invalid_argument("--init " + from_dir + ": " + what + " '" + kv.key() +
                                    "' is missing or has another shape");
      }
      kv.value().copy_(*s);
    }
  };
  copy_all(from.named_parameters(true), to.named_parameters(true), "parameters");
  copy_all(from.named_buffers(true), to.named_buffers(true), "buffers");
}

at::Tensor crop(const at::Tensor& t, int unit) {
  if (!t.defined() || t.numel() == 0) return t;
  const int64_t frames = t.size(1) - t.size(1) % unit;
  if (frames <= 0) throw std::invalid_argument("train_vqvae: windows shorter than one code");
  return frames == t.size(1) ? t : t.narrow(1, 0, frames);
}

}  // namespace

VqvaeValMetrics evaluate_vqvae(VqvaeImpl& model, const at::Tensor& val, const at::Tensor& mean, const at::Tensor& std,
                               int64_t batch, int64_t max_windows) {
  VqvaeValMetrics m;
  if (!val.defined() || val.numel() == 0) return m;
  const bool was_training = model.is_training();
  model.eval();
  torch::NoGradGuard no_grad;
  const int64_t n = max_windows > 0 ? std::min(max_windows, val.size(0)) : val.size(0);
  double sum_recon = 0, sum_commit = 0, sum_mpjpe = 0;
  int64_t frames = 0;
  for (int64_t s = 0; s < n; s += batch) {
    const int64_t b = std::min(batch, n - s);
    const auto x = val.narrow(0, s, b);
    const auto out = model.forward(x);
    sum_recon += torch::mse_loss(out.recon, x).item<double>() * b;
    sum_commit += out.commit.item<double>() * b;
    const auto e = mpjpe_per_frame_m(features_to_joints(out.recon, mean, std), features_to_joints(x, mean, std));
    sum_mpjpe += e.sum().item<double>();
    frames += e.numel();
  }
  model.train(was_training);
  m.windows = n;
  m.recon_mse = sum_recon / n;
  m.commit = sum_commit / n;
  m.mpjpe_mm = 1000.0 * sum_mpjpe / std::max<int64_t>(frames, 1);
  return m;
}

VqvaeTrainResult train_vqvae(const VqvaeConfig& cfg, const at::Tensor& train_in, const at::Tensor& val_in,
                             const at::Tensor& mean, const at::Tensor& std, const VqvaeTrainOptions& opt) {
  check_windows(train_in, "train");
  check_windows(val_in, "val");
  if (!train_in.defined() || train_in.size(0) == 0) throw std::invalid_argument("train_vqvae: no training windows");
  if (opt.out_dir.empty()) throw std::invalid_argument("train_vqvae: out_dir is empty");
  const auto& tc = cfg.train;
  const auto train = crop(train_in, cfg.frames_per_code());
  const auto val = crop(val_in, cfg.frames_per_code());
  const auto mean_t = mean.to(torch::kFloat).reshape({kFeatureDim});
  const auto std_t = std.to(torch::kFloat).reshape({kFeatureDim});

  fs::create_directories(opt.out_dir);
  TrainCheckpoint ckpt{fs::path(opt.out_dir) / "checkpoint"};
  const bool resuming = resolve_resume(opt.out_dir, ckpt, opt.resume, kVqvaeInfoFile);
  auto log = make_train_logger(opt.out_dir, "vqvae-train", resuming, opt.console);
  // What a resumed run must share with the one it continues: the recipe and the data (the architecture is
  // checked with it).
  nlohmann::json cfg_json;
  vqvae_config_to_json(cfg, cfg_json);
  const nlohmann::json recipe = train_recipe(cfg_json.at("train"));
  const nlohmann::json data_id = opt.dataset_manifest_sha256;
  // The normalisation too: a resume without the first run's --init would take the dataset's statistics.
  const auto values = [](const at::Tensor& t) {
    const auto c = t.contiguous();
    return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  };
  const nlohmann::json norm_id = {{"mean", values(mean_t)}, {"std", values(std_t)}};

  model::set_compute_threads(tc.threads);
  torch::manual_seed(tc.seed);
  auto model = make_vqvae(cfg);
  model->train();
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(tc.lr));
  const int64_t n = train.size(0);
  const int64_t batch = std::min<int64_t>(tc.batch, n);
  if (batch < tc.batch) log->warn("batch {} exceeds the {} training windows; using {}", tc.batch, n, batch);
  WindowSampler sampler(n, batch, tc.seed);
  const int64_t epoch_steps = std::max<int64_t>(1, n / batch);
  const int64_t val_every = tc.val_every > 0 ? tc.val_every : epoch_steps;

  int step = 0;
  nlohmann::json init_info;
  if (resuming) {
    const auto st = ckpt.load(*model, adam,
                              {{"architecture", architecture_json(cfg)},
                               {"recipe", recipe},
                               {"dataset", data_id},
                               {"normalisation", norm_id}});
    sampler.restore(st.at("sampler"));
    step = st.at("step").get<int>();
    log->info("resumed from {} at step {} (log lines above for later steps were not checkpointed)", ckpt.dir.string(),
              step);
  } else if (opt.resume) {
    log->warn("resume requested but {} has no checkpoint; starting fresh", ckpt.dir.string());
  } else if (fs::exists(fs::path(opt.out_dir) / kVqvaeInfoFile)) {
    log->warn("{} holds a finished model; it is replaced when this run ends", opt.out_dir);
  }
  if (opt.init != nullptr) {
    // Kept in model.json also when resuming, so the provenance of a warm-started model survives a stop.
    if (!resuming) copy_weights(*opt.init->model, *model, opt.init->dir);
    init_info = {{"dir", opt.init->dir},
                 {"steps", opt.init->info.value("training", nlohmann::json::object()).value("steps", 0)}};
    if (!resuming) log->info("weights initialised from {} ({} steps)", opt.init->dir, init_info["steps"].get<int>());
  }
  log->info(
      "vqvae '{}' ({}): {} parameters, {} parts x {} codes x {} dims, width {}; {} train / {} val windows of {} "
      "frames; batch {}, lr {}, {} steps ({} per epoch), threads {}",
      cfg.name, model->kind(), model->parameter_count(), model->num_parts(), cfg.codebook_size, cfg.code_dim, cfg.width,
      n, val.defined() ? val.size(0) : 0, train.size(1), batch, tc.lr, tc.steps, epoch_steps, tc.threads);

  VqvaeTrainResult res;
  const auto t_start = Clock::now();
  auto t_last = t_start;
  int step_last = step;
  double acc_loss = 0, acc_recon = 0, acc_commit = 0, acc_joint = 0;
  int acc_n = 0;
  const bool joint_loss = tc.joint_loss_weight > 0;
  // Codes chosen at least once since the last progress line ("usage"), per part.
  auto codes_seen = torch::zeros({model->num_parts(), cfg.codebook_size}, torch::kBool);

  auto validate = [&]() {
    res.val = evaluate_vqvae(*model, val, mean_t, std_t, 64, tc.val_max_windows);
    if (res.val.windows > 0) {
      log->info("val step {} epoch {}: recon {:.5f} commit {:.3g} mpjpe {:.2f} mm ({} windows)", step, sampler.epoch(),
                res.val.recon_mse, res.val.commit, res.val.mpjpe_mm, res.val.windows);
    }
  };

  auto save_checkpoint = [&]() {
    ckpt.save(*model, adam,
              {{"step", step},
               {"sampler", sampler.state()},
               {"architecture", architecture_json(cfg)},
               {"recipe", recipe},
               {"dataset", data_id},
               {"normalisation", norm_id}});
  };

  while (step < tc.steps) {
    if (opt.stop_at_step > 0 && step >= opt.stop_at_step) break;
    if (opt.stop_requested != nullptr && opt.stop_requested->load()) break;  // checkpointed below
    const auto idx = sampler.next();
    const auto x = train.index_select(0, torch::tensor(idx, torch::kLong));
    // Denoising: the model sees noisy features and is scored against the clean ones (and their joints).
    const auto out = model->forward(tc.feature_noise_std > 0 ? x + torch::randn_like(x) * tc.feature_noise_std : x);
    const auto recon = torch::mse_loss(out.recon, x);
    auto loss = recon + cfg.commit_beta * out.commit;
    at::Tensor joint;
    if (joint_loss) {
      at::Tensor gt;
      {
        torch::NoGradGuard ng;
        gt = features_to_joints(x, mean_t, std_t);
      }
      joint = root_relative_joint_mse(features_to_joints(out.recon, mean_t, std_t), gt);
      loss = loss + tc.joint_loss_weight * joint;
    }
    const double lr = scheduled_lr(tc.lr_schedule, tc.lr, tc.lr_min, step, tc.steps);
    set_learning_rate(adam, lr);
    adam.zero_grad();
    loss.backward();
    adam.step();
    ++step;

    const double l = loss.item<double>();
    if (!std::isfinite(l)) {
      // The update just taken came from this loss: stop before it reaches a checkpoint or the model.
      throw std::runtime_error("training diverged: loss " + std::to_string(l) + " at step " + std::to_string(step) +
                               "; the last checkpoint (" + ckpt.dir.string() + ") is kept");
    }
    res.loss.push_back(l);
    acc_loss += l;
    acc_recon += recon.item<double>();
    acc_commit += out.commit.item<double>();
    if (joint_loss) acc_joint += joint.item<double>();
    ++acc_n;
    for (int p = 0; p < model->num_parts(); ++p) {
      codes_seen[p].index_fill_(0, out.indices.select(1, p).reshape({-1}), true);
    }
    if (step % tc.log_every == 0 || step == tc.steps) {
      const auto now = Clock::now();
      const double dt = std::chrono::duration<double>(now - t_last).count();
      const double rate = dt > 0 ? (step - step_last) / dt : 0;
      double alive = 0;
      for (double u : model->codebook_alive()) alive += u;
      alive /= model->num_parts();
      const double used = codes_seen.to(torch::kDouble).mean().item<double>();
      const double ppl = out.perplexity.mean().item<double>();
      log->info(
          "step {}/{} loss {:.5f} recon {:.5f} commit {:.3g}{} usage {:.1f}% alive {:.1f}% ppl {:.1f} "
          "lr {:.3g} {:.2f} steps/s eta {}",
          step, tc.steps, acc_loss / acc_n, acc_recon / acc_n, acc_commit / acc_n,
          joint_loss ? fmt::format(" joint {:.3g}", acc_joint / acc_n) : std::string(), 100.0 * used, 100.0 * alive,
          ppl, lr, rate, format_duration(rate > 0 ? (tc.steps - step) / rate : -1));
      codes_seen.zero_();
      t_last = now;
      step_last = step;
      acc_loss = acc_recon = acc_commit = acc_joint = 0;
      acc_n = 0;
    }
    if (step % val_every == 0 && step < tc.steps) validate();
    if (tc.checkpoint_every > 0 && step % tc.checkpoint_every == 0 && step < tc.steps) {
      save_checkpoint();
    }
  }

  res.step = step;
  res.seconds = std::chrono::duration<double>(Clock::now() - t_start).count();
  res.steps_per_s = res.seconds > 0 ? res.loss.size() / res.seconds : 0;
  res.finished = step >= tc.steps;
  if (!res.finished) {
    save_checkpoint();
    log->info("stopped at step {} (checkpoint {}); resume to continue", step, ckpt.dir.string());
    model->eval();
    res.model = model;
    return res;
  }

  validate();
  nlohmann::json training = {{"dataset_manifest_sha256", opt.dataset_manifest_sha256},
                             {"dataset_dir", opt.dataset_dir},
                             {"steps", step},
                             {"epochs", static_cast<double>(step) / epoch_steps},
                             {"train_windows", n},
                             {"val_windows", val.defined() ? val.size(0) : 0},
                             {"frames", train.size(1)},
                             {"seconds_last_run", res.seconds},
                             {"steps_per_s_last_run", res.steps_per_s},
                             {"threads", tc.threads},
                             {"seed", tc.seed}};
  if (!init_info.empty()) training["init_from"] = init_info;
  nlohmann::json final_metrics = {{"codebook_alive", model->codebook_alive()}};
  if (!res.loss.empty()) final_metrics["train_loss_last_step"] = res.loss.back();
  if (res.val.windows > 0) {
    final_metrics["val_recon_mse"] = res.val.recon_mse;
    final_metrics["val_commit"] = res.val.commit;
    final_metrics["val_mpjpe_mm"] = res.val.mpjpe_mm;
    final_metrics["val_windows_used"] = res.val.windows;
  }
  training["final"] = final_metrics;
  model->eval();
  require_finite(*model, opt.out_dir + ": the trained model was not written");
  save_vqvae(opt.out_dir, *model, mean_t, std_t, training);
  (void)load_vqvae(opt.out_dir);  // read back before the checkpoint goes: a model that does not load is no model
  if (!opt.keep_checkpoint) ckpt.remove();
  log->info("finished {} steps in {}; model written to {}", step, format_duration(res.seconds), opt.out_dir);
  res.model = model;
  return res;
}

}  // namespace ego4o::model
