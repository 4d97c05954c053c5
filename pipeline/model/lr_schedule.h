// Learning-rate schedules shared by the trainers: plain functions of the step, so a resumed run
// continues the same curve from its checkpointed step.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>

namespace ego4o::core {
class ConfigReader;
}

namespace ego4o::model {

// "constant": lr throughout (the Ego4o code: its StepLR never fires). "cosine": a half cosine from lr at
// step 0 to lr_min at `total_steps` (SGDR without restarts), the usual way to spend a fixed step budget.
inline double scheduled_lr(const std::string& schedule, double lr, double lr_min, int step, int total_steps) {
  if (schedule != "cosine" || total_steps <= 0) return lr;
  const double x = std::clamp(static_cast<double>(step) / total_steps, 0.0, 1.0);
  return lr_min + 0.5 * (lr - lr_min) * (1.0 + std::cos(M_PI * x));
}

inline bool is_lr_schedule(const std::string& s) { return s == "constant" || s == "cosine"; }

// Reads and checks a trainer's `lr_schedule` and `lr_min` (in [0, lr]) from its `train` block; every trainer
// config reads them through this.
void read_lr_schedule(core::ConfigReader& r, double lr, std::string& schedule, double& lr_min);

}  // namespace ego4o::model
