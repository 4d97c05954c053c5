// The learning-rate schedule keys every trainer config shares.
#include "pipeline/model/lr_schedule.h"

#include "pipeline/core/config.h"

namespace ego4o::model {

void read_lr_schedule(core::ConfigReader& r, double lr, std::string& schedule, double& lr_min) {
  r.get("lr_schedule", schedule);
  r.check(is_lr_schedule(schedule), "lr_schedule", "must be 'constant' or 'cosine', got '" + schedule + "'");
  r.get("lr_min", lr_min);
  r.check(lr_min >= 0 && lr_min <= lr, "lr_min", "must be in [0, lr]");
}

}  // namespace ego4o::model
