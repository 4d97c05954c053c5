// The estimator table and the built-in kinematic estimator's factory.
#include "daemon/runtime/estimators.h"

#include <stdexcept>

namespace ego4o::runtime {

EstimatorTable& EstimatorTable::add(std::string kind, EstimatorFactory make, std::string description) {
  if (!make) throw std::invalid_argument("EstimatorTable::add: no factory for '" + kind + "'");
  for (auto& e : entries_) {
    if (e.kind == kind) {
      e.make = make;
      e.description = std::move(description);
      return *this;
    }
  }
  entries_.push_back({std::move(kind), make, std::move(description)});
  return *this;
}

const EstimatorEntry* EstimatorTable::find(std::string_view kind) const {
  for (const auto& e : entries_) {
    if (e.kind == kind) return &e;
  }
  return nullptr;
}

std::string EstimatorTable::known_kinds() const {
  std::string s;
  for (const auto& e : entries_) {
    if (!s.empty()) s += ", ";
    s += e.kind;
  }
  return s.empty() ? "(none)" : s;
}

std::unique_ptr<stream::PoseEstimator> EstimatorTable::make(const stream::EstimatorSpec& spec) const {
  const EstimatorEntry* e = find(spec.kind);
  if (!e) {
    throw std::runtime_error("model.kind '" + spec.kind + "' is not available in this build (known: " + known_kinds() +
                             ")");
  }
  auto est = e->make(spec);
  if (!est) throw std::runtime_error("model.kind '" + spec.kind + "': the factory returned no estimator");
  return est;
}

std::unique_ptr<stream::PoseEstimator> make_kinematic_estimator(const stream::EstimatorSpec& spec) {
  return std::make_unique<stream::KinematicEstimator>(spec);
}

EstimatorTable builtin_estimators() {
  EstimatorTable t;
  t.add("kinematic", &make_kinematic_estimator,
        "no model: the rest pose with each sensor's bone following its calibrated orientation (tests, fallback)");
  return t;
}

}  // namespace ego4o::runtime
