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
  // Throws "<what> is not finite" when the average holds a NaN or an infinity.
  void require_finite(const std::string& what) const;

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
// the trainer's own JSON (state.json: step, sampler states, architecture, recipe). Written to DIR.tmp and
// synced, then swapped in through DIR.old (DIR -> DIR.old, DIR.tmp -> DIR, DIR.old removed), so that a kill or
// a power cut at any point leaves one complete checkpoint: DIR, else DIR.old, which exists() and load() fall
// back to.
struct TrainCheckpoint {
  std::filesystem::path dir;

  bool exists() const;
  bool has_weight_average() const;  // the run kept one (ema.pt)
  int step() const;                 // the saved step (state.json), -1 when there is none
  void remove() const;              // DIR, DIR.old and DIR.tmp (a finished run)
  // Refuses non-finite weights (or average): a diverged step must not replace the last good checkpoint.
  void save(torch::nn::Module& module, torch::optim::Adam& adam, const nlohmann::json& state,
            const WeightEma* ema = nullptr) const;
  // Reads state.json, checks that each key of `must_match` holds the same value there (kind, architecture,
  // recipe, dataset), naming the first field that differs, then restores weights, optimizer, generator and
  // (given `ema` and an ema.pt) the weight average. Returns the state; errors name the file.
  nlohmann::json load(torch::nn::Module& module, torch::optim::Adam& adam, const nlohmann::json& must_match,
                      WeightEma* ema = nullptr) const;

 private:
  std::filesystem::path live() const;  // DIR, or DIR.old after a swap cut short; empty when neither is complete
};

// Decides, before anything is written to `out_dir`, whether a run resumes (docs/TRAINING.md "Resuming").
// Refuses what would lose work: a checkpoint there without `resume` (its run would be replaced), and `resume`
// where a finished model (`model_file`) has no checkpoint (it would be trained again from scratch and
// overwritten). `resume` with neither starts fresh (false; the caller says so).
bool resolve_resume(const std::filesystem::path& out_dir, const TrainCheckpoint& ckpt, bool resume,
                    const std::string& model_file = "model.json");

// The keys of a config's `train` block that must not change when a run resumes (all but checkpoint, log and
// validation intervals and threads, which change nothing a run computes but its speed).
nlohmann::json train_recipe(nlohmann::json train);

// Throws "<what>: ... not finite" when a parameter or buffer of `module` holds a NaN or an infinity.
void require_finite(const torch::nn::Module& module, const std::string& what);

// A logger writing OUT_DIR/train.log (appended when resuming) and, with `console`, stdout.
std::shared_ptr<spdlog::logger> make_train_logger(const std::string& out_dir, const std::string& name, bool append,
                                                  bool console);

// "1h05m" / "3m07s" for an ETA; "?" for a negative or absurd value.
std::string format_duration(double seconds);

// Every parameter group of `adam` to learning rate `lr` (the schedules set it each step).
void set_learning_rate(torch::optim::Adam& adam, double lr);

}  // namespace ego4o::model
