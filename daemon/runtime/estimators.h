// The explicit table of pose estimators the daemon can run (model.kind), and the model-free one it always has.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/stream/estimator.h"

namespace ego4o::runtime {

// Builds an estimator for one stream; throws std::runtime_error (naming the model file) on failure.
using EstimatorFactory = std::unique_ptr<stream::PoseEstimator> (*)(const stream::EstimatorSpec& spec);

struct EstimatorEntry {
  std::string kind;  // model.kind
  EstimatorFactory make = nullptr;
  std::string description;
};

// An explicit, ordered list (STYLE.md: no link-time self-registration). The runtime library knows
// only the model-free "kinematic" estimator; daemon/ adds the libtorch ones (daemon_estimators()
// in daemon/cmd_serve.cpp), so this library builds and tests without libtorch.
class EstimatorTable {
 public:
  EstimatorTable& add(std::string kind, EstimatorFactory make, std::string description);  // replaces a kind
  const EstimatorEntry* find(std::string_view kind) const;
  // Throws std::runtime_error naming the kind and the known kinds when `spec.kind` is not listed.
  std::unique_ptr<stream::PoseEstimator> make(const stream::EstimatorSpec& spec) const;
  std::string known_kinds() const;  // "kinematic, capture"
  const std::vector<EstimatorEntry>& entries() const { return entries_; }

 private:
  std::vector<EstimatorEntry> entries_;
};

std::unique_ptr<stream::PoseEstimator> make_kinematic_estimator(const stream::EstimatorSpec& spec);

// {"kinematic"}: what the runtime offers without a model.
EstimatorTable builtin_estimators();

}  // namespace ego4o::runtime
