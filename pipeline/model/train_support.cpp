// Sampler, checkpoint, logger and progress helpers shared by the three trainers.
#include "pipeline/model/train_support.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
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

bool all_finite(const at::Tensor& t) {
  torch::NoGradGuard ng;
  return torch::isfinite(t).all().item<bool>();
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

void WeightEma::require_finite(const std::string& what) const {
  for (const auto& t : avg_) {
    if (!all_finite(t)) throw std::runtime_error(what + " is not finite");
  }
}

namespace {

fs::path with_suffix(const fs::path& dir, const char* suffix) { return dir.string() + suffix; }

// fsync of a file or a directory (a rename is durable only once its directory is synced).
void sync_path(const fs::path& p) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error(p.string() + ": cannot be opened to sync: " + std::strerror(errno));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) throw std::runtime_error(p.string() + ": fsync failed: " + std::strerror(err));
}

// The path and value of the first leaf where `saved` and `now` differ ("train.lr: 0.0005 in the checkpoint,
// 0.001 now"), for a refusal that says what to put back.
std::string first_difference(const json& saved, const json& now, const std::string& path) {
  if (saved.is_object() && now.is_object()) {
    for (const auto& [k, v] : now.items()) {
      const std::string p = path + "." + k;
      if (!saved.contains(k)) return p + ": absent in the checkpoint, " + v.dump() + " now";
      if (saved.at(k) != v) return first_difference(saved.at(k), v, p);
    }
    for (const auto& [k, v] : saved.items()) {
      if (!now.contains(k)) return path + "." + k + ": " + v.dump() + " in the checkpoint, absent now";
    }
  }
  std::string a = saved.dump(), b = now.dump();
  if (a.size() > 120) a = a.substr(0, 117) + "...";
  if (b.size() > 120) b = b.substr(0, 117) + "...";
  return path + ": " + a + " in the checkpoint, " + b + " now";
}

}  // namespace

fs::path TrainCheckpoint::live() const {
  if (fs::exists(dir / "state.json")) return dir;
  const fs::path old = with_suffix(dir, ".old");
  if (fs::exists(old / "state.json")) return old;  // killed between the two renames of a save
  return {};
}

bool TrainCheckpoint::exists() const { return !live().empty(); }

bool TrainCheckpoint::has_weight_average() const {
  const fs::path d = live();
  return !d.empty() && fs::exists(d / "ema.pt");
}

int TrainCheckpoint::step() const {
  const fs::path d = live();
  if (d.empty()) return -1;
  try {
    std::ifstream f(d / "state.json");
    return json::parse(f).value("step", -1);
  } catch (const json::exception&) {
    return -1;
  }
}

void TrainCheckpoint::remove() const {
  fs::remove_all(dir);
  fs::remove_all(with_suffix(dir, ".old"));
  fs::remove_all(with_suffix(dir, ".tmp"));
}

bool resolve_resume(const fs::path& out_dir, const TrainCheckpoint& ckpt, bool resume, const std::string& model_file) {
  if (ckpt.exists()) {
    if (resume) return true;
    throw std::runtime_error(ckpt.dir.string() + " holds an unfinished run (step " + std::to_string(ckpt.step()) +
                             "): --resume continues it; to start over, remove it or give another --out");
  }
  if (resume && fs::exists(out_dir / model_file)) {
    throw std::runtime_error(out_dir.string() + " holds a finished model (" + model_file +
                             ") and no checkpoint: there is nothing to resume; without --resume the model is trained "
                             "again from scratch and replaced");
  }
  return false;
}

json train_recipe(json train) {
  for (const char* k : {"checkpoint_every", "log_every", "val_every", "val_max_windows", "threads"}) train.erase(k);
  return train;
}

void require_finite(const torch::nn::Module& module, const std::string& what) {
  for (const auto& item : module.named_parameters()) {
    if (!all_finite(item.value())) throw std::runtime_error(what + ": parameter " + item.key() + " is not finite");
  }
  for (const auto& item : module.named_buffers()) {
    if (item.value().is_floating_point() && !all_finite(item.value())) {
      throw std::runtime_error(what + ": buffer " + item.key() + " is not finite");
    }
  }
}

void TrainCheckpoint::save(torch::nn::Module& module, torch::optim::Adam& adam, const json& state,
                           const WeightEma* ema) const {
  require_finite(module, dir.string() + ": not saved, the last checkpoint is kept (training diverged?)");
  if (ema) ema->require_finite(dir.string() + ": not saved, the last checkpoint is kept: the weight average");
  const fs::path tmp = with_suffix(dir, ".tmp");
  const fs::path old = with_suffix(dir, ".old");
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
  for (const auto& e : fs::directory_iterator(tmp)) sync_path(e.path());
  sync_path(tmp);
  // DIR -> DIR.old only when DIR is complete; after a save cut short between the renames DIR is absent and
  // DIR.old is the checkpoint, kept until the new one is in place.
  if (fs::exists(dir / "state.json")) {
    fs::remove_all(old);
    fs::rename(dir, old);
  } else {
    fs::remove_all(dir);
  }
  fs::rename(tmp, dir);
  sync_path(dir.parent_path().empty() ? fs::path(".") : dir.parent_path());
  fs::remove_all(old);
}

json TrainCheckpoint::load(torch::nn::Module& module, torch::optim::Adam& adam, const json& must_match,
                           WeightEma* ema) const {
  const fs::path d = live();
  if (d.empty()) throw std::runtime_error(dir.string() + ": no checkpoint (state.json) to resume");
  const auto state_file = (d / "state.json").string();
  json st;
  try {
    std::ifstream f(state_file);
    st = json::parse(f);
  } catch (const json::exception& e) {
    throw std::runtime_error(state_file + ": unreadable checkpoint state: " + e.what());
  }
  for (const auto& [key, want] : must_match.items()) {
    if (!st.contains(key) || st.at(key) != want) {
      const std::string what = st.contains(key) ? first_difference(st.at(key), want, key) : key + ": not recorded";
      throw std::runtime_error(state_file + ": the checkpoint was trained with another " + key + " (" + what +
                               "); resume with the run's own settings, or start a fresh run in another --out");
    }
  }
  load_module_weights(module, (d / "model.pt").string());
  torch::serialize::InputArchive oa;
  oa.load_from((d / "optimizer.pt").string());
  adam.load(oa);
  torch::serialize::InputArchive ra;
  ra.load_from((d / "rng.pt").string());
  at::Tensor rng;
  ra.read("torch_rng", rng);
  set_generator_state(rng);
  // A checkpoint of a run without the average resumes with one that starts now (the caller says so).
  if (ema && has_weight_average()) ema->load((d / "ema.pt").string());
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
