// Sampler, checkpoint, logger and progress helpers shared by the three trainers.
#include "pipeline/model/train_support.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <fstream>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "pipeline/model/vqvae_io.h"

namespace ego4o::model {

namespace fs = std::filesystem;
using nlohmann::json;

WindowSampler::WindowSampler(int64_t windows, int64_t batch, uint64_t seed) : n_(windows), batch_(batch), rng_(seed) {
  if (windows <= 0 || batch <= 0 || batch > windows) {
    throw std::invalid_argument("WindowSampler: batch " + std::to_string(batch) + " of " + std::to_string(windows) +
                                " windows");
  }
  shuffle();
}

std::vector<int64_t> WindowSampler::next() {
  if (cursor_ + batch_ > n_) {
    ++epoch_;
    shuffle();
  }
  std::vector<int64_t> b(perm_.begin() + cursor_, perm_.begin() + cursor_ + batch_);
  cursor_ += batch_;
  return b;
}

json WindowSampler::state() const {
  std::ostringstream s;
  s << rng_;
  return {{"rng", s.str()}, {"perm", perm_}, {"cursor", cursor_}, {"epoch", epoch_}};
}

void WindowSampler::restore(const json& j) {
  std::istringstream s(j.at("rng").get<std::string>());
  s >> rng_;
  perm_ = j.at("perm").get<std::vector<int64_t>>();
  cursor_ = j.at("cursor").get<int64_t>();
  epoch_ = j.at("epoch").get<int64_t>();
  if (static_cast<int64_t>(perm_.size()) != n_) {
    throw std::runtime_error("the checkpoint's sampler has " + std::to_string(perm_.size()) +
                             " windows, the dataset has " + std::to_string(n_));
  }
}

void WindowSampler::shuffle() {
  perm_.resize(n_);
  for (int64_t i = 0; i < n_; ++i) perm_[i] = i;
  for (int64_t i = n_ - 1; i > 0; --i) std::swap(perm_[i], perm_[rng_() % static_cast<uint64_t>(i + 1)]);
  cursor_ = 0;
}

namespace {

at::Tensor generator_state() {
  auto gen = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(gen.mutex());
  return gen.get_state();
}

void set_generator_state(const at::Tensor& s) {
  auto gen = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(gen.mutex());
  gen.set_state(s);
}

}  // namespace

WeightEma::WeightEma(torch::nn::Module& module, double decay, int64_t start_step)
    : params_(module.parameters()), decay_(decay), start_step_(start_step) {
  if (!(decay > 0 && decay < 1)) throw std::invalid_argument("WeightEma: decay must be in (0, 1)");
  if (start_step < 0) throw std::invalid_argument("WeightEma: start step must be >= 0");
}

void WeightEma::update(int64_t step) {
  if (step < start_step_) return;
  torch::NoGradGuard ng;
  if (updates_ == 0) {
    avg_.clear();
    for (const auto& p : params_) avg_.push_back(p.detach().clone());
  } else {
    for (size_t i = 0; i < params_.size(); ++i) avg_[i].mul_(decay_).add_(params_[i].detach(), 1.0 - decay_);
  }
  ++updates_;
}

WeightEma::Applied::Applied(WeightEma& ema) : ema_(ema) {
  if (!ema_.has_average()) return;
  for (const auto& p : ema_.params_) live_.push_back(p.detach().clone());
  ema_.copy_to_module();
}

WeightEma::Applied::~Applied() {
  torch::NoGradGuard ng;
  for (size_t i = 0; i < live_.size(); ++i) ema_.params_[i].detach().copy_(live_[i]);
}

void WeightEma::copy_to_module() {
  if (!has_average()) return;
  torch::NoGradGuard ng;
  for (size_t i = 0; i < params_.size(); ++i) params_[i].detach().copy_(avg_[i]);
}

void WeightEma::save(const std::string& path) const {
  torch::serialize::OutputArchive a;
  a.write("updates", torch::tensor(updates_, torch::kLong));
  a.write("decay", torch::tensor(decay_, torch::kDouble));
  a.write("start_step", torch::tensor(start_step_, torch::kLong));
  for (size_t i = 0; i < avg_.size(); ++i) a.write("p" + std::to_string(i), avg_[i]);
  a.save_to(path);
}

void WeightEma::load(const std::string& path) {
  torch::serialize::InputArchive a;
  a.load_from(path);
  at::Tensor n;
  a.read("updates", n);
  const int64_t updates = n.item<int64_t>();
  // Another decay or start would mix two averages under the new settings' name.
  at::Tensor decay, start;
  if (!a.try_read("decay", decay) || !a.try_read("start_step", start) || decay.item<double>() != decay_ ||
      start.item<int64_t>() != start_step_) {
    throw std::runtime_error(path +
                             ": the weight average was kept with another train.weight_ema or "
                             "train.weight_ema_start; resume with the run's own settings or start a fresh run");
  }
  // Exactly one entry per parameter, of its shape and type (an entry past the last one means a larger model).
  std::vector<at::Tensor> avg;
  for (size_t i = 0; updates > 0 && i <= params_.size(); ++i) {
    at::Tensor t;
    const bool found = a.try_read("p" + std::to_string(i), t);
    const bool fits = i < params_.size()
                          ? found && t.sizes().equals(params_[i].sizes()) && t.scalar_type() == params_[i].scalar_type()
                          : !found;
    if (!fits) throw std::runtime_error(path + ": the weight average does not match the model's parameters");
    if (found) avg.push_back(t);
  }
  avg_ = std::move(avg);
  updates_ = updates;
}

bool TrainCheckpoint::exists() const { return fs::exists(dir / "state.json"); }

bool TrainCheckpoint::has_weight_average() const { return fs::exists(dir / "ema.pt"); }

void TrainCheckpoint::save(torch::nn::Module& module, torch::optim::Adam& adam, const json& state,
                           const WeightEma* ema) const {
  const fs::path tmp = dir.string() + ".tmp";
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  save_module_weights(module, (tmp / "model.pt").string());
  torch::serialize::OutputArchive oa;
  adam.save(oa);
  oa.save_to((tmp / "optimizer.pt").string());
  torch::serialize::OutputArchive ra;
  ra.write("torch_rng", generator_state());
  ra.save_to((tmp / "rng.pt").string());
  if (ema) ema->save((tmp / "ema.pt").string());
  {
    std::ofstream f((tmp / "state.json").string());
    f << state.dump() << "\n";
    f.close();  // the last flush can fail too (disk full): check after it, before the rename
    if (!f) throw std::runtime_error((tmp / "state.json").string() + ": cannot be written");
  }
  fs::remove_all(dir);
  fs::rename(tmp, dir);
}

json TrainCheckpoint::load(torch::nn::Module& module, torch::optim::Adam& adam, const json& must_match,
                           WeightEma* ema) const {
  const auto state_file = (dir / "state.json").string();
  json st;
  try {
    std::ifstream f(state_file);
    st = json::parse(f);
  } catch (const json::exception& e) {
    throw std::runtime_error(state_file + ": unreadable checkpoint state: " + e.what());
  }
  for (const auto& [key, want] : must_match.items()) {
    if (!st.contains(key) || st.at(key) != want) {
      throw std::runtime_error(state_file + ": the checkpoint was trained with another " + key +
                               " (model or architecture); start a fresh run or use another --out");
    }
  }
  load_module_weights(module, (dir / "model.pt").string());
  torch::serialize::InputArchive oa;
  oa.load_from((dir / "optimizer.pt").string());
  adam.load(oa);
  torch::serialize::InputArchive ra;
  ra.load_from((dir / "rng.pt").string());
  at::Tensor rng;
  ra.read("torch_rng", rng);
  set_generator_state(rng);
  // A checkpoint of a run without the average resumes with one that starts now (the caller says so).
  if (ema && has_weight_average()) ema->load((dir / "ema.pt").string());
  return st;
}

std::shared_ptr<spdlog::logger> make_train_logger(const std::string& out_dir, const std::string& name, bool append,
                                                  bool console) {
  std::vector<spdlog::sink_ptr> sinks;
  sinks.push_back(
      std::make_shared<spdlog::sinks::basic_file_sink_mt>((fs::path(out_dir) / "train.log").string(), !append));
  if (console) sinks.push_back(std::make_shared<spdlog::sinks::stdout_color_sink_mt>());
  auto log = std::make_shared<spdlog::logger>(name, sinks.begin(), sinks.end());
  log->set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] %v");
  log->flush_on(spdlog::level::info);
  return log;
}

std::string format_duration(double s) {
  if (!(s >= 0) || s > 1e7) return "?";
  const auto t = static_cast<int64_t>(s + 0.5);
  char buf[32];
  if (t >= 3600) {
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", static_cast<long>(t / 3600), static_cast<long>(t / 60 % 60));
  } else {
    std::snprintf(buf, sizeof buf, "%ldm%02lds", static_cast<long>(t / 60), static_cast<long>(t % 60));
  }
  return buf;
}

void set_learning_rate(torch::optim::Adam& adam, double lr) {
  for (auto& g : adam.param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
}

}  // namespace ego4o::model
