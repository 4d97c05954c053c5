// Training loops of the encoder (Eq. 1 against the frozen VQ-VAE) and the IMUPoser baseline: shared sampler,
// subset draws, progress lines, validation, checkpoints and resume (ego4o-code.md §2, imu-synthesis.md §3-4).
#include "pipeline/capture/train_capture.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <optional>
#include <random>
#include <set>
#include <sstream>

#include "pipeline/capture/capture_model.h"
#include "pipeline/capture/imu_setups.h"
#include "pipeline/capture/inputs.h"
#include "pipeline/dataset/dataset.h"
#include "pipeline/model/lr_schedule.h"
#include "pipeline/model/recover.h"
#include "pipeline/model/threads.h"
#include "pipeline/model/train_support.h"
#include "pipeline/model/vqvae.h"
#include "pipeline/model/vqvae_io.h"

namespace ego4o::capture {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;

// Batches from one or more pools of windows (one per window length, since a batch is one tensor): each step
// picks a pool with probability proportional to its frames, then takes that pool's next batch. A single pool
// draws nothing from the pool RNG, so a one-dataset run keeps its batch sequence (and checkpoint layout).
class PoolSampler {
 public:
  PoolSampler(const std::vector<int64_t>& windows, const std::vector<int64_t>& frames, int64_t batch, uint64_t seed)
      : rng_(seed ^ 0x9001ull) {
    double total = 0;
    for (size_t i = 0; i < windows.size(); ++i) {
      pools_.emplace_back(windows[i], std::min(batch, windows[i]), seed + 7919ull * i);
      total += static_cast<double>(windows[i] * frames[i]);
      cumulative_.push_back(total);
    }
    for (auto& c : cumulative_) c /= total;
  }

  std::pair<size_t, std::vector<int64_t>> next() {
    size_t p = 0;
    if (pools_.size() > 1) {
      const double u = static_cast<double>(rng_() >> 11) * 0x1.0p-53;
      while (p + 1 < pools_.size() && u >= cumulative_[p]) ++p;
    }
    return {p, pools_[p].next()};
  }

  // Probability of drawing pool p.
  double share(size_t p) const { return cumulative_[p] - (p == 0 ? 0.0 : cumulative_[p - 1]); }

  json state() const {
    if (pools_.size() == 1) return pools_[0].state();
    json pools = json::array();
    for (const auto& s : pools_) pools.push_back(s.state());
    std::ostringstream r;
    r << rng_;
    return {{"pools", pools}, {"pool_rng", r.str()}};
  }

  void restore(const json& j) {
    if (pools_.size() == 1) {
      pools_[0].restore(j);
      return;
    }
    if (!j.contains("pools") || j.at("pools").size() != pools_.size()) {
      throw std::runtime_error("checkpoint sampler has another number of training pools (datasets)");
    }
    for (size_t i = 0; i < pools_.size(); ++i) pools_[i].restore(j.at("pools")[i]);
    std::istringstream r(j.at("pool_rng").get<std::string>());
    r >> rng_;
  }

 private:
  std::vector<model::WindowSampler> pools_;
  std::vector<double> cumulative_;
  std::mt19937_64 rng_;
};

// Each sample's active set, uniform over the configured setups (ego4o-code.md §2: uniform over 25 keys).
class SetupSampler {
 public:
  SetupSampler(std::vector<ImuSetup> setups, uint64_t seed) : setups_(std::move(setups)), rng_(seed ^ 0x5e7095ull) {}
  std::vector<core::ImuMask> draw(size_t n) {
    std::vector<core::ImuMask> out(n);
    for (auto& m : out) m = setups_[rng_() % setups_.size()].mask;
    return out;
  }
  // The fixed validation schedule: window w gets setup w mod n.
  core::ImuMask scheduled(int64_t window) const { return setups_[static_cast<size_t>(window) % setups_.size()].mask; }
  std::string state() const {
    std::ostringstream s;
    s << rng_;
    return s.str();
  }
  void restore(const std::string& st) {
    std::istringstream s(st);
    s >> rng_;
  }
  size_t size() const { return setups_.size(); }

 private:
  std::vector<ImuSetup> setups_;
  std::mt19937_64 rng_;
};

// One split as tensors: imu [N, T, 5, 12] (views of the dataset's buffers), normalised features and joints,
// frames cut to a multiple of 4 (the token step) so that both models see the same frames.
struct SplitTensors {
  at::Tensor imu, features, joints;
  int64_t windows() const { return imu.defined() ? imu.size(0) : 0; }
};

SplitTensors split_tensors(const dataset::Split& s, bool noisy, const at::Tensor& mean, const at::Tensor& std,
                           const char* name) {
  SplitTensors out;
  if (s.windows == 0) return out;
  const int64_t n = s.windows, t = s.frames, t4 = t - t % kFramesPerToken;
  if (t4 <= 0) throw std::invalid_argument(std::string(name) + " split: windows shorter than one token step");
  const auto& imu = noisy && !s.imu_noisy.empty() ? s.imu_noisy : s.imu;
  const int64_t expect_imu = n * t * dataset::kImuLocations * dataset::kImuValues;
  if (static_cast<int64_t>(imu.size()) != expect_imu || static_cast<int64_t>(s.features.size()) != n * t * 263 ||
      static_cast<int64_t>(s.joints.size()) != n * t * 22 * 3) {
    throw std::invalid_argument(std::string(name) + " split: tensor sizes do not match windows x frames");
  }
  auto* imu_p = const_cast<float*>(imu.data());
  out.imu =
      torch::from_blob(imu_p, {n, t, dataset::kImuLocations, dataset::kImuValues}, torch::kFloat).narrow(1, 0, t4);
  out.joints = torch::from_blob(const_cast<float*>(s.joints.data()), {n, t, 22, 3}, torch::kFloat).narrow(1, 0, t4);
  const auto raw = torch::from_blob(const_cast<float*>(s.features.data()), {n, t, 263}, torch::kFloat).narrow(1, 0, t4);
  out.features = model::normalise_features(raw, mean, std).contiguous();
  return out;
}

// What differs between the encoder and the baseline; the loop, checkpoints and logs are shared.
struct StepResult {
  at::Tensor loss;
  std::vector<std::pair<const char*, double>> terms;  // logged means, e.g. ce, recon, acc
};

struct TrainHooks {
  std::string kind;  // "encoder" | "baseline"
  torch::nn::Module* module = nullptr;
  json architecture;  // must match to resume
  json resume_keys;   // must match too: {"recipe": ..., "datasets": [...], ("vqvae": ...)}
  std::function<StepResult(size_t pool, const at::Tensor& idx, const at::Tensor& active)> step;
  std::function<CaptureValMetrics()> validate;
};

// The shared checkpoint (weights, Adam, generator) plus the capture trainers' samplers; `kind` keeps an
// encoder run from resuming a baseline's checkpoint and the reverse.
struct Checkpoint {
  model::TrainCheckpoint files;
  bool exists() const { return files.exists(); }
  const fs::path& dir() const { return files.dir; }

  // `history` (the validations so far) rides along so that model.json's training.validation of a resumed
  // run lists the validations from before the stop too.
  void save(torch::nn::Module& module, torch::optim::Adam& opt, int step, const PoolSampler& sampler,
            const SetupSampler& setups, const TrainHooks& hooks, const model::WeightEma* ema,
            const json& history) const {
    json state = {{"kind", hooks.kind},
                  {"step", step},
                  {"sampler", sampler.state()},
                  {"setup_rng", setups.state()},
                  {"architecture", hooks.architecture},
                  {"validation_history", history}};
    state.update(hooks.resume_keys);
    files.save(module, opt, state, ema);
  }

  int load(torch::nn::Module& module, torch::optim::Adam& opt, PoolSampler& sampler, SetupSampler& setups,
           const TrainHooks& hooks, model::WeightEma* ema, json& history) const {
    json must_match = {{"kind", hooks.kind}, {"architecture", hooks.architecture}};
    must_match.update(hooks.resume_keys);
    const json st = files.load(module, opt, must_match, ema);
    sampler.restore(st.at("sampler"));
    setups.restore(st.at("setup_rng").get<std::string>());
    // Checkpoints written before the history was kept have none: the model then lists this run's only.
    history = st.value("validation_history", json::array());
    if (!history.is_array()) throw std::runtime_error(files.dir.string() + ": validation_history is not an array");
    return st.at("step").get<int>();
  }
};

// OUT_DIR with its checkpoint and train.log; `resuming` when --resume found a checkpoint there.
struct RunDir {
  Checkpoint ckpt;
  bool resuming = false;
  std::shared_ptr<spdlog::logger> log;
};

RunDir open_run_dir(const CaptureTrainOptions& opt) {
  fs::create_directories(opt.out_dir);
  Checkpoint ckpt{{fs::path(opt.out_dir) / "checkpoint"}};
  const bool resuming = model::resolve_resume(opt.out_dir, ckpt.files, opt.resume);
  RunDir r{ckpt, resuming, model::make_train_logger(opt.out_dir, "capture-train", resuming, opt.console)};
  if (opt.resume && !r.resuming) {
    r.log->warn("resume requested but {} has no checkpoint; starting fresh", r.ckpt.dir().string());
  } else if (!r.resuming && fs::exists(fs::path(opt.out_dir) / "model.json")) {
    r.log->warn("{} holds a finished model; it is replaced when this run ends", opt.out_dir);
  }
  return r;
}

json val_json(const CaptureValMetrics& v, bool encoder) {
  json j = {{"feature_mse", v.feature_mse}, {"mpjpe_mm", v.mpjpe_mm}, {"windows", v.windows}};
  if (encoder) {
    j["ce"] = v.ce;
    j["code_accuracy"] = v.code_accuracy;
    j["mpjpe_expected_mm"] = v.mpjpe_expected_mm;
  }
  return j;
}

// The shared loop over the training pools (training_pools). Returns with res.step / finished / loss / val /
// history filled; the caller writes the model. With a weight average the module ends holding it, and res.val
// is its validation.
void run_loop(const CaptureTrainSettings& tc, TrainHooks& hooks, const std::vector<SplitTensors>& pools,
              const CaptureTrainOptions& opt, const RunDir& run, CaptureTrainResult& res, int64_t& epoch_steps_out) {
  spdlog::logger& log = *run.log;
  const Checkpoint& ckpt = run.ckpt;
  std::vector<int64_t> pool_windows, pool_frames;
  int64_t n_train = 0;
  for (const auto& p : pools) {
    pool_windows.push_back(p.windows());
    pool_frames.push_back(p.imu.size(1));
    n_train += p.windows();
  }
  const int64_t batch = std::min<int64_t>(tc.batch, pool_windows[0]);
  if (batch < tc.batch)
    log.warn("batch {} exceeds the {} training windows; using {}", tc.batch, pool_windows[0], batch);
  PoolSampler sampler(pool_windows, pool_frames, batch, tc.seed);
  res.pool_steps.assign(pools.size(), 0);
  for (size_t p = 0; pools.size() > 1 && p < pools.size(); ++p) {
    log.info("training pool {}: {} windows of {} frames, drawn for {:.1f}% of the steps", p, pool_windows[p],
             pool_frames[p], 100.0 * sampler.share(p));
  }
  SetupSampler setups(parse_setups(tc.setups), tc.seed);
  const int64_t epoch_steps = std::max<int64_t>(1, n_train / batch);
  epoch_steps_out = epoch_steps;
  const int total = tc.steps > 0 ? tc.steps : static_cast<int>(tc.epochs * epoch_steps);
  res.total_steps = total;
  const int64_t val_every = tc.val_every > 0 ? tc.val_every : epoch_steps;

  std::vector<at::Tensor> params = hooks.module->parameters();
  torch::optim::Adam adam(params, torch::optim::AdamOptions(tc.lr));
  std::optional<model::WeightEma> ema;
  if (tc.weight_ema > 0) ema.emplace(*hooks.module, tc.weight_ema, tc.weight_ema_start);
  model::WeightEma* ema_ptr = ema ? &*ema : nullptr;
  int step = 0;
  if (run.resuming) {
    step = ckpt.load(*hooks.module, adam, sampler, setups, hooks, ema_ptr, res.history);
    log.info("resumed from {} at step {} (log lines above for later steps were not checkpointed)", ckpt.dir().string(),
             step);
    if (ema && step >= tc.weight_ema_start && !ema->has_average()) {
      log.warn("the checkpoint keeps no weight average; averaging starts at step {}", step + 1);
    }
    if (!ema && ckpt.files.has_weight_average()) {
      log.warn(
          "the checkpoint keeps a weight average but train.weight_ema is 0: the model will hold the trained "
          "weights");
    }
  }
  log.info("{} steps ({} per epoch of {} windows, batch {}), lr {} ({}), {} setups drawn uniformly, threads {}", total,
           epoch_steps, n_train, batch, tc.lr, tc.lr_schedule, setups.size(), tc.threads);
  if (ema) log.info("weight average: decay {} from step {}", tc.weight_ema, tc.weight_ema_start);
  if (ema && tc.weight_ema_start > total) {
    log.warn("train.weight_ema_start {} is past the run's {} steps: nothing is averaged", tc.weight_ema_start, total);
  }

  const auto t_start = Clock::now();
  double val_seconds = 0;
  auto t_last = t_start;
  double val_since_last = 0;
  int step_last = step;
  std::vector<std::pair<const char*, double>> acc_terms;
  double acc_loss = 0;
  int acc_n = 0;

  // The trained weights, then (once it exists) the weight average; each logged, both in the history.
  CaptureValMetrics val_ema;
  auto validate = [&]() {
    const auto t0 = Clock::now();
    auto log_val = [&](const char* label, const CaptureValMetrics& v, double dt) {
      if (hooks.kind == "encoder") {
        log.info(
            "val{} step {} epoch {:.1f}: ce {:.4f} acc {:.2f}% feature mse {:.4f} mpjpe {:.2f} mm argmax, "
            "{:.2f} mm expected at T 1 ({} windows, {:.1f} s)",
            label, step, static_cast<double>(step) / epoch_steps, v.ce, 100.0 * v.code_accuracy, v.feature_mse,
            v.mpjpe_mm, v.mpjpe_expected_mm, v.windows, dt);
      } else {
        log.info("val{} step {} epoch {:.1f}: feature mse {:.4f} mpjpe {:.2f} mm ({} windows, {:.1f} s)", label, step,
                 static_cast<double>(step) / epoch_steps, v.feature_mse, v.mpjpe_mm, v.windows, dt);
      }
    };
    res.val = hooks.validate();
    const auto t1 = Clock::now();
    if (res.val.windows > 0) log_val("", res.val, std::chrono::duration<double>(t1 - t0).count());
    const bool averaged = ema && ema->has_average();
    if (averaged) {
      const model::WeightEma::Applied swap(*ema);
      val_ema = hooks.validate();
    }
    const auto t2 = Clock::now();
    const double dt = std::chrono::duration<double>(t2 - t0).count();
    val_seconds += dt;
    val_since_last += dt;
    if (res.val.windows == 0) return;
    json h = val_json(res.val, hooks.kind == "encoder");
    h["step"] = step;
    h["epoch"] = static_cast<double>(step) / epoch_steps;
    if (averaged) {
      h["weight_ema"] = val_json(val_ema, hooks.kind == "encoder");
      log_val(" (weight average)", val_ema, std::chrono::duration<double>(t2 - t1).count());
    }
    res.history.push_back(h);
  };

  while (step < total) {
    if (opt.stop_at_step > 0 && step >= opt.stop_at_step) break;
    if (opt.stop_requested != nullptr && opt.stop_requested->load()) break;  // checkpointed below
    const auto [pool, idx_v] = sampler.next();
    ++res.pool_steps[pool];
    const auto idx = torch::tensor(idx_v, torch::kLong);
    const auto active = mask_tensor(setups.draw(idx_v.size()));
    hooks.module->train();
    // A function of the step alone, so a resumed run follows the uninterrupted run's schedule.
    const double lr = model::scheduled_lr(tc.lr_schedule, tc.lr, tc.lr_min, step, total);
    model::set_learning_rate(adam, lr);
    StepResult r = hooks.step(pool, idx, active);
    adam.zero_grad();
    r.loss.backward();
    if (tc.grad_clip > 0) torch::nn::utils::clip_grad_norm_(params, tc.grad_clip);
    adam.step();
    ++step;
    if (ema) ema->update(step);

    const double l = r.loss.item<double>();
    if (!std::isfinite(l))
      throw std::runtime_error("training diverged: loss " + std::to_string(l) + " at step " + std::to_string(step));
    res.loss.push_back(l);
    acc_loss += l;
    if (acc_terms.empty())
      acc_terms = r.terms;
    else
      for (size_t i = 0; i < r.terms.size() && i < acc_terms.size(); ++i) acc_terms[i].second += r.terms[i].second;
    ++acc_n;
    if (step % tc.log_every == 0 || step == total) {
      const auto now = Clock::now();
      const double dt = std::chrono::duration<double>(now - t_last).count() - val_since_last;
      const double rate = dt > 0 ? (step - step_last) / dt : 0;
      std::string terms;
      for (const auto& [k, v] : acc_terms) terms += fmt::format(" {} {:.4f}", k, v / acc_n);
      log.info("step {}/{} epoch {:.2f} loss {:.4f}{} lr {:.3g} {:.2f} steps/s eta {}", step, total,
               static_cast<double>(step) / epoch_steps, acc_loss / acc_n, terms, lr, rate,
               model::format_duration(rate > 0 ? (total - step) / rate : -1));
      t_last = now;
      val_since_last = 0;
      step_last = step;
      acc_loss = 0;
      acc_terms.clear();
      acc_n = 0;
    }
    if (step % val_every == 0 && step < total) validate();
    if (tc.checkpoint_every > 0 && step % tc.checkpoint_every == 0 && step < total) {
      ckpt.save(*hooks.module, adam, step, sampler, setups, hooks, ema_ptr, res.history);
    }
  }
  res.step = step;
  res.seconds = std::chrono::duration<double>(Clock::now() - t_start).count();
  const double train_seconds = res.seconds - val_seconds;
  res.steps_per_s = train_seconds > 0 ? res.loss.size() / train_seconds : 0;
  res.finished = step >= total;
  if (res.pool_steps.size() > 1) {
    std::string per_pool;
    for (const int64_t n : res.pool_steps) per_pool += (per_pool.empty() ? "" : ", ") + std::to_string(n);
    log.info("steps of this run per training pool: {}", per_pool);
  }
  if (!res.finished) {
    ckpt.save(*hooks.module, adam, step, sampler, setups, hooks, ema_ptr, res.history);
    log.info("stopped at step {} (checkpoint {}); resume to continue", step, ckpt.dir().string());
    return;
  }
  validate();
  if (ema && ema->has_average()) {
    ema->copy_to_module();
    res.val = val_ema;
    res.ema_updates = ema->updates();
    log.info("the model keeps the weight average of the last {} steps (decay {})", ema->updates(), tc.weight_ema);
  }
}

void check_dataset(const dataset::Dataset& data, const CaptureTrainOptions& opt, const char* who) {
  if (data.train.windows == 0) throw std::invalid_argument(std::string(who) + ": the dataset has no training windows");
  if (data.train.frames < kFramesPerToken) throw std::invalid_argument(std::string(who) + ": windows are too short");
  std::set<std::string> val_subjects(data.val.subject.begin(), data.val.subject.end());
  for (const auto* extra : opt.extra_train) {
    const std::string name = std::string(who) + ": extra training dataset " + (extra ? extra->dir : "<null>");
    if (!extra || extra->train.windows == 0) throw std::invalid_argument(name + " has no training windows");
    if (extra->train.frames < kFramesPerToken) throw std::invalid_argument(name + ": windows are too short");
    if (std::abs(extra->fps - data.fps) > 1e-6) {
      throw std::invalid_argument(name + " is at " + std::to_string(extra->fps) + " fps, the main dataset at " +
                                  std::to_string(data.fps));
    }
    if (!data.train.imu_noisy.empty() && extra->train.imu_noisy.empty()) {
      throw std::invalid_argument(name + " was built without noisy IMUs, the main dataset with");
    }
    // A subject validated on must never be trained on (split by subject, ../shared/data/README.md).
    for (const auto& subj : extra->train.subject) {
      if (val_subjects.count(subj)) {
        throw std::invalid_argument(name + " trains on subject '" + subj + "', a validation subject of " + data.dir);
      }
    }
  }
}

// The training pools: the main dataset's train split, then each extra one's.
std::vector<SplitTensors> training_pools(const dataset::Dataset& data, const CaptureTrainOptions& opt, bool noisy,
                                         const at::Tensor& mean, const at::Tensor& stdv) {
  std::vector<SplitTensors> pools;
  pools.push_back(split_tensors(data.train, noisy, mean, stdv, "train"));
  for (const auto* extra : opt.extra_train)
    pools.push_back(split_tensors(extra->train, noisy, mean, stdv, "extra train"));
  return pools;
}

json provenance(const dataset::Dataset& data, const CaptureTrainOptions& opt, const CaptureTrainSettings& tc,
                const CaptureTrainResult& res, int64_t epoch_steps, int64_t frames, bool noisy_used) {
  json t = {{"dataset_manifest_sha256", data.manifest_sha256},
            {"dataset_dir", data.dir},
            {"fps", data.fps},
            {"steps", res.step},
            {"epochs", static_cast<double>(res.step) / epoch_steps},
            {"train_windows", data.train.windows},
            {"val_windows", data.val.windows},
            {"frames", frames},
            {"train_inputs", noisy_used ? "imu_noisy" : "imu"},
            {"val_inputs", "imu"},
            {"setups", tc.setups},
            {"seconds_last_run", res.seconds},
            {"steps_per_s_last_run", res.steps_per_s},
            {"threads", tc.threads},
            {"seed", tc.seed},
            {"validation", res.history}};
  if (tc.weight_ema > 0) {
    t["weight_ema"] = {{"decay", tc.weight_ema}, {"start_step", tc.weight_ema_start}, {"updates", res.ema_updates}};
  }
  if (!opt.extra_train.empty()) {
    json extra = json::array();
    for (const auto* d : opt.extra_train) {
      extra.push_back({{"dataset_dir", d->dir},
                       {"dataset_manifest_sha256", d->manifest_sha256},
                       {"train_windows", d->train.windows},
                       {"frames", d->train.frames - d->train.frames % kFramesPerToken}});
    }
    t["extra_train"] = extra;
  }
  if (!res.loss.empty()) t["train_loss_last_step"] = res.loss.back();
  return t;
}

json architecture_of(json cfg) {
  cfg.erase("train");
  cfg.erase("name");
  cfg.erase("code_temperature");  // inference only: a resumed run may be calibrated differently
  return cfg;
}

// The recipe and the training data a resumed run must share with the run it continues.
json resume_keys_of(const json& cfg, const dataset::Dataset& data, const CaptureTrainOptions& opt) {
  json datasets = json::array({data.manifest_sha256});
  for (const auto* extra : opt.extra_train) datasets.push_back(extra->manifest_sha256);
  return {{"recipe", model::train_recipe(cfg.at("train"))}, {"datasets", datasets}};
}

}  // namespace

CaptureTrainResult train_encoder(const EncoderConfig& cfg, const model::LoadedVqvae& vq, const dataset::Dataset& data,
                                 const CaptureTrainOptions& opt) {
  check_dataset(data, opt, "train_encoder");
  if (opt.out_dir.empty()) throw std::invalid_argument("train_encoder: out_dir is empty");
  if (!vq.model) throw std::invalid_argument("train_encoder: no VQ-VAE");
  auto& vqvae = *vq.model;
  if (vqvae.num_parts() != core::kNumSlots) {
    throw std::invalid_argument("train_encoder: the encoder needs the six-part VQ-VAE (one codebook per slot)");
  }
  if (vqvae.frames_per_code() != kFramesPerToken) {
    throw std::invalid_argument("train_encoder: the VQ-VAE must have 4 frames per code (down_t 2), as the tokens");
  }
  const auto& tc = cfg.train;
  const RunDir run = open_run_dir(opt);
  const Checkpoint& ckpt = run.ckpt;
  const auto& log = run.log;

  model::set_compute_threads(tc.threads);
  torch::manual_seed(tc.seed);
  vqvae.eval();
  for (auto& p : vqvae.parameters()) p.set_requires_grad(false);  // frozen decoder (seed §6.2.2)

  const auto mean = vq.mean.to(torch::kFloat).reshape({263});
  const auto stdv = vq.std.to(torch::kFloat).reshape({263});
  {
    const auto dm = torch::from_blob(const_cast<float*>(data.mean.data()), {263}, torch::kFloat);
    const auto ds = torch::from_blob(const_cast<float*>(data.std.data()), {263}, torch::kFloat);
    const double dmax =
        std::max((dm - mean).abs().max().item<double>(), ((ds - stdv).abs() / stdv).max().item<double>());
    if (dmax > 1e-3) {
      log->warn("the dataset's feature statistics differ from the VQ-VAE's (max {:.3g}); using the VQ-VAE's", dmax);
    }
  }
  const bool noisy = tc.noisy_input && !data.train.imu_noisy.empty();
  const std::vector<SplitTensors> pools = training_pools(data, opt, noisy, mean, stdv);
  const SplitTensors va = split_tensors(data.val, false, mean, stdv, "val");
  const int64_t k = vqvae.codebook_size();

  // GT codes once (the VQ-VAE never changes).
  auto encode_all = [&](const at::Tensor& feats) {
    torch::NoGradGuard ng;
    std::vector<at::Tensor> out;
    for (int64_t s = 0; s < feats.size(0); s += 64)
      out.push_back(vqvae.encode(feats.narrow(0, s, std::min<int64_t>(64, feats.size(0) - s))));
    return torch::cat(out).contiguous();
  };
  const auto t_codes = Clock::now();
  std::vector<at::Tensor> codes_tr;
  int64_t n_train = 0;
  for (const auto& p : pools) {
    codes_tr.push_back(encode_all(p.features));
    n_train += p.windows();
  }
  const at::Tensor codes_va = va.windows() > 0 ? encode_all(va.features) : at::Tensor();
  log->info("GT codes of {} train + {} val windows in {:.1f} s", n_train, va.windows(),
            std::chrono::duration<double>(Clock::now() - t_codes).count());

  auto enc = MultiModalEncoder(cfg, k);
  const bool paper_loss = cfg.loss == EncoderLoss::kPaper;
  log->info(
      "encoder '{}': {} parameters (d {} x {} layers, width2 {} x {} layers, K {}, slot embedding {}); loss {} "
      "lambda {} through {} latents, joint loss weight {}; VQ-VAE {} ({}); inputs {}",
      cfg.name, enc->parameter_count(), cfg.d_model, cfg.layers1, cfg.width2, cfg.layers2, k,
      cfg.slot_embedding ? "on" : "off", to_string(cfg.loss), cfg.lambda, cfg.recon_latents, cfg.joint_loss_weight,
      vq.dir, vqvae.kind(), noisy ? "imu_noisy" : "imu");

  TrainHooks hooks;
  hooks.kind = "encoder";
  hooks.module = enc.ptr().get();
  json cj;
  encoder_config_to_json(cfg, cj);
  hooks.architecture = architecture_of(cj);
  hooks.architecture["codebook_size"] = k;
  hooks.resume_keys = resume_keys_of(cj, data, opt);
  // The target codes come from the VQ-VAE: another one (its training record differs) makes another run.
  hooks.resume_keys["vqvae"] = vq.info.is_object() ? vq.info.value("training", json::object()) : json::object();
  hooks.step = [&](size_t pool, const at::Tensor& idx, const at::Tensor& active) {
    const SplitTensors& tr = pools[pool];
    const auto tokens = build_imu_tokens(tr.imu.index_select(0, idx), active);
    const auto logits = enc->forward(tokens);  // [B, 6, S, K]
    const auto codes = codes_tr[pool].index_select(0, idx);
    const auto ce = torch::nn::functional::cross_entropy(logits.reshape({-1, k}), codes.reshape({-1}));
    StepResult r;
    r.loss = ce;
    r.terms.emplace_back("ce", ce.item<double>());
    if (cfg.lambda > 0 || cfg.joint_loss_weight > 0) {
      const auto weights =
          cfg.recon_latents == "expected" ? torch::softmax(logits, -1) : gumbel_softmax_hard(logits, cfg.gumbel_tau);
      const auto latents = codes_to_latents(weights, vqvae);
      const auto decoded = vqvae.decode_latents(latents);  // [B, T, 263] normalised
      // The decoded joints once, for whichever terms use them.
      const bool need_joints = paper_loss || cfg.joint_loss_weight > 0;
      const auto joints = need_joints ? model::features_to_joints(decoded, mean, stdv) : at::Tensor();
      const auto gt_joints = need_joints ? tr.joints.index_select(0, idx) : at::Tensor();
      const auto recon = paper_loss ? 1000.0 * (joints - gt_joints).norm(2, -1).mean()
                                    : torch::mse_loss(decoded, tr.features.index_select(0, idx));
      r.loss = ce + cfg.lambda * recon;
      r.terms.emplace_back(paper_loss ? "joint_mm" : "recon", recon.item<double>());
      if (cfg.joint_loss_weight > 0) {
        const auto joint = model::root_relative_joint_mse(joints, gt_joints);
        r.loss = r.loss + cfg.joint_loss_weight * joint;
        r.terms.emplace_back("joint", joint.item<double>());
      }
    }
    torch::NoGradGuard ng;
    r.terms.emplace_back("acc", (logits.argmax(-1) == codes).to(torch::kFloat).mean().item<double>());
    return r;
  };
  SetupSampler schedule(parse_setups(tc.setups), 0);
  hooks.validate = [&]() {
    CaptureValMetrics m;
    if (va.windows() == 0) return m;
    torch::NoGradGuard ng;
    enc->eval();
    const int64_t n = tc.val_max_windows > 0 ? std::min<int64_t>(tc.val_max_windows, va.windows()) : va.windows();
    double ce = 0, acc = 0, mse = 0, mpjpe = 0, mpjpe_expected = 0;
    int64_t frames = 0;
    for (int64_t s = 0; s < n; s += 64) {
      const int64_t b = std::min<int64_t>(64, n - s);
      std::vector<core::ImuMask> masks(static_cast<size_t>(b));
      for (int64_t i = 0; i < b; ++i) masks[i] = schedule.scheduled(s + i);
      const auto logits = enc->forward(build_imu_tokens(va.imu.narrow(0, s, b), masks));
      const auto codes = codes_va.narrow(0, s, b);
      ce += torch::nn::functional::cross_entropy(logits.reshape({-1, k}), codes.reshape({-1})).item<double>() * b;
      acc += (logits.argmax(-1) == codes).to(torch::kFloat).mean().item<double>() * b;
      const auto decoded = vqvae.decode_latents(latents_from_logits(vqvae, logits, CodeDecoding::kArgmax));
      mse += torch::mse_loss(decoded, va.features.narrow(0, s, b)).item<double>() * b;
      const auto joints = model::recover_from_ric(model::denormalise_features(decoded, mean, stdv));
      const auto e = model::mpjpe_per_frame_m(joints, va.joints.narrow(0, s, b));
      mpjpe += e.sum().item<double>();
      frames += e.numel();
      // At the raw logits (T 1), whatever the config's code_temperature: the temperature is calibrated after
      // training, and the log stays comparable across runs and with the runs before the key existed.
      const auto soft = vqvae.decode_latents(latents_from_logits(vqvae, logits, CodeDecoding::kExpected, 1.0));
      const auto soft_joints = model::recover_from_ric(model::denormalise_features(soft, mean, stdv));
      mpjpe_expected += model::mpjpe_per_frame_m(soft_joints, va.joints.narrow(0, s, b)).sum().item<double>();
    }
    m.windows = n;
    m.ce = ce / n;
    m.code_accuracy = acc / n;
    m.feature_mse = mse / n;
    m.mpjpe_mm = 1000.0 * mpjpe / std::max<int64_t>(frames, 1);
    m.mpjpe_expected_mm = 1000.0 * mpjpe_expected / std::max<int64_t>(frames, 1);
    return m;
  };

  CaptureTrainResult res;
  int64_t epoch_steps = 1;
  run_loop(tc, hooks, pools, opt, run, res, epoch_steps);
  enc->eval();
  if (!res.finished) {
    auto m = std::make_shared<CaptureModel>();
    m->kind = CaptureKind::kEncoder;
    m->encoder_config = cfg;
    m->code_temperature = cfg.code_temperature;
    m->encoder = enc;
    m->vqvae = vq.model;
    m->vqvae_dir = vq.dir;
    m->mean = mean;
    m->std = stdv;
    res.model = m;
    return res;
  }
  json training = provenance(data, opt, tc, res, epoch_steps, pools[0].imu.size(1), noisy);
  training["final"] = val_json(res.val, true);
  training["loss"] = to_string(cfg.loss);
  training["lambda"] = cfg.lambda;
  training["joint_loss_weight"] = cfg.joint_loss_weight;
  model::require_finite(*enc, opt.out_dir + ": the trained encoder was not written");
  save_encoder_model(opt.out_dir, *enc, vq, training);
  res.model = load_capture_model(opt.out_dir);  // read back before the checkpoint goes
  if (!opt.keep_checkpoint) ckpt.files.remove();
  log->info("finished {} steps in {} ({:.2f} steps/s); model written to {}", res.step,
            model::format_duration(res.seconds), res.steps_per_s, opt.out_dir);
  return res;
}

CaptureTrainResult train_baseline(const BaselineConfig& cfg, const dataset::Dataset& data,
                                  const CaptureTrainOptions& opt) {
  check_dataset(data, opt, "train_baseline");
  if (opt.out_dir.empty()) throw std::invalid_argument("train_baseline: out_dir is empty");
  const auto& tc = cfg.train;
  const RunDir run = open_run_dir(opt);
  const Checkpoint& ckpt = run.ckpt;
  const auto& log = run.log;

  model::set_compute_threads(tc.threads);
  torch::manual_seed(tc.seed);
  const auto mean = torch::from_blob(const_cast<float*>(data.mean.data()), {263}, torch::kFloat).clone();
  const auto stdv = torch::from_blob(const_cast<float*>(data.std.data()), {263}, torch::kFloat).clone();
  if (!(stdv > 0).all().item<bool>()) throw std::invalid_argument("train_baseline: the dataset's std must be > 0");
  const bool noisy = tc.noisy_input && !data.train.imu_noisy.empty();
  const std::vector<SplitTensors> pools = training_pools(data, opt, noisy, mean, stdv);
  const SplitTensors va = split_tensors(data.val, false, mean, stdv, "val");

  auto net = ImuPoserBaseline(cfg);
  const double jw = cfg.joint_loss_weight;
  log->info("baseline '{}': {} parameters (Linear 60->{}, {}-layer {}LSTM {}); joint loss weight {}; inputs {}",
            cfg.name, net->parameter_count(), cfg.hidden, cfg.layers, cfg.bidirectional ? "bi" : "", cfg.hidden, jw,
            noisy ? "imu_noisy" : "imu");

  TrainHooks hooks;
  hooks.kind = "baseline";
  hooks.module = net.ptr().get();
  json cj;
  baseline_config_to_json(cfg, cj);
  hooks.architecture = architecture_of(cj);
  hooks.architecture.erase("joint_loss_weight");  // a loss weight, not the architecture: in the recipe below
  hooks.resume_keys = resume_keys_of(cj, data, opt);
  hooks.resume_keys["recipe"]["joint_loss_weight"] = cfg.joint_loss_weight;
  hooks.step = [&](size_t pool, const at::Tensor& idx, const at::Tensor& active) {
    const SplitTensors& tr = pools[pool];
    const auto pred = net->forward(build_baseline_inputs(tr.imu.index_select(0, idx), active));
    const auto mse = torch::mse_loss(pred, tr.features.index_select(0, idx));
    StepResult r;
    r.loss = mse;
    r.terms.emplace_back("mse", mse.item<double>());
    if (jw > 0) {
      const auto joint =
          model::root_relative_joint_mse(model::features_to_joints(pred, mean, stdv), tr.joints.index_select(0, idx));
      r.loss = mse + jw * joint;
      r.terms.emplace_back("joint", joint.item<double>());
    }
    return r;
  };
  SetupSampler schedule(parse_setups(tc.setups), 0);
  hooks.validate = [&]() {
    CaptureValMetrics m;
    if (va.windows() == 0) return m;
    torch::NoGradGuard ng;
    net->eval();
    const int64_t n = tc.val_max_windows > 0 ? std::min<int64_t>(tc.val_max_windows, va.windows()) : va.windows();
    double mse = 0, mpjpe = 0;
    int64_t frames = 0;
    for (int64_t s = 0; s < n; s += 64) {
      const int64_t b = std::min<int64_t>(64, n - s);
      std::vector<core::ImuMask> masks(static_cast<size_t>(b));
      for (int64_t i = 0; i < b; ++i) masks[i] = schedule.scheduled(s + i);
      const auto pred = net->forward(build_baseline_inputs(va.imu.narrow(0, s, b), mask_tensor(masks)));
      mse += torch::mse_loss(pred, va.features.narrow(0, s, b)).item<double>() * b;
      const auto joints = model::recover_from_ric(model::denormalise_features(pred, mean, stdv));
      const auto e = model::mpjpe_per_frame_m(joints, va.joints.narrow(0, s, b));
      mpjpe += e.sum().item<double>();
      frames += e.numel();
    }
    m.windows = n;
    m.feature_mse = mse / n;
    m.mpjpe_mm = 1000.0 * mpjpe / std::max<int64_t>(frames, 1);
    return m;
  };

  CaptureTrainResult res;
  int64_t epoch_steps = 1;
  run_loop(tc, hooks, pools, opt, run, res, epoch_steps);
  net->eval();
  if (!res.finished) {
    auto m = std::make_shared<CaptureModel>();
    m->kind = CaptureKind::kBaseline;
    m->baseline_config = cfg;
    m->baseline = net;
    m->mean = mean;
    m->std = stdv;
    res.model = m;
    return res;
  }
  json training = provenance(data, opt, tc, res, epoch_steps, pools[0].imu.size(1), noisy);
  training["final"] = val_json(res.val, false);
  model::require_finite(*net, opt.out_dir + ": the trained baseline was not written");
  save_baseline_model(opt.out_dir, *net, mean, stdv, training);
  res.model = load_capture_model(opt.out_dir);  // read back before the checkpoint goes
  if (!opt.keep_checkpoint) ckpt.files.remove();
  log->info("finished {} steps in {} ({:.2f} steps/s); model written to {}", res.step,
            model::format_duration(res.seconds), res.steps_per_s, opt.out_dir);
  return res;
}

}  // namespace ego4o::capture
