// What every trainer (VQ-VAE, encoder, baseline) needs around its step: an epoch sampler whose state can be
// checkpointed exactly, the on-disk checkpoint, the train.log logger and the progress-line helpers. The loops
// themselves stay with their models, since what they log and validate differs.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

namespace spdlog {
class logger;
}

namespace ego4o::model {

// Batches of window indices from a fresh shuffle every epoch; the last partial batch of an epoch is
// dropped (as T2M-GPT's drop_last). Own RNG, so that a resumed run draws the same batches.
class WindowSampler {
 public:
  WindowSampler(int64_t windows, int64_t batch, uint64_t seed);

  std::vector<int64_t> next();
  nlohmann::json state() const;
  // Throws if the state holds another number of windows (the dataset changed since the checkpoint).
  void restore(const nlohmann::json& state);
  int64_t epoch() const { return epoch_; }

 private:
  void shuffle();

  int64_t n_, batch_;
  std::mt19937_64 rng_;
  std::vector<int64_t> perm_;
  int64_t cursor_ = 0, epoch_ = 0;
};

// An exponential moving average of a module's parameters (Polyak averaging). A constant-rate run's last
// weights swing between validations (docs/RESULTS.md, "Capacity"); the average over the last part of the run
// does not. Parameters only: the capture models have no buffers that training changes.
class WeightEma {
 public:
  // Averages from optimiser step `start_step` on (counted after the step: update(start_step) takes a copy).
  WeightEma(torch::nn::Module& module, double decay, int64_t start_step);

  // Call after each optimiser step with the number of steps taken so far.
  void update(int64_t step);
  bool has_average() const { return updates_ > 0; }
  int64_t updates() const { return updates_; }

  // While a guard lives the module holds the averaged weights; the trained ones come back when it dies.
  class Applied {
   public:
    explicit Applied(WeightEma& ema);
    ~Applied();
    Applied(const Applied&) = delete;
    Applied& operator=(const Applied&) = delete;

   private:
    WeightEma& ema_;
    std::vector<at::Tensor> live_;
  };

  // Overwrites the module's weights with the average for good (the end of a run).
  void copy_to_module();

  void save(const std::string& path) const;
  // Throws, naming the file, if it holds another number or shape of parameters, or was kept with another
  // decay or start step.
  void load(const std::string& path);

 private:
  std::vector<at::Tensor> params_;  // the module's own tensors (shared storage)
  std::vector<at::Tensor> avg_;
  double decay_;
  int64_t start_step_;
  int64_t updates_ = 0;
};

// A resumable training state in one directory: the module's weights (model.pt), Adam's moments
// (optimizer.pt), libtorch's CPU generator (rng.pt), the weight average when the run keeps one (ema.pt) and
// the trainer's own JSON (state.json: step, sampler states, architecture). Written to DIR.tmp and renamed, so
// a kill mid-write leaves the previous checkpoint.
struct TrainCheckpoint {
  std::filesystem::path dir;

  bool exists() const;
  bool has_weight_average() const;  // the run kept one (ema.pt)
  void save(torch::nn::Module& module, torch::optim::Adam& adam, const nlohmann::json& state,
            const WeightEma* ema = nullptr) const;
  // Reads state.json, checks that each key of `must_match` holds the same value there (kind, architecture),
  // then restores weights, optimizer, generator and (given `ema` and an ema.pt) the weight average. Returns the
  // state; errors name the file.
  nlohmann::json load(torch::nn::Module& module, torch::optim::Adam& adam, const nlohmann::json& must_match,
                      WeightEma* ema = nullptr) const;
};

// A logger writing OUT_DIR/train.log (appended when resuming) and, with `console`, stdout.
std::shared_ptr<spdlog::logger> make_train_logger(const std::string& out_dir, const std::string& name, bool append,
                                                  bool console);

// "1h05m" / "3m07s" for an ETA; "?" for a negative or absurd value.
std::string format_duration(double seconds);

// Every parameter group of `adam` to learning rate `lr` (the schedules set it each step).
void set_learning_rate(torch::optim::Adam& adam, double lr);

}  // namespace ego4o::model
