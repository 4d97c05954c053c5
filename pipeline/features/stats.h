// Normalisation statistics of the 263-d features: mean and per-group pooled std (humanml3d.md §9), save/load.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/features/layout.h"

namespace ego4o::features {

struct FeatureStats {
  std::array<float, kFeatureDim> mean{};
  std::array<float, kFeatureDim> std{};

  // x <- (x - mean) / std, row by row, in place; and the inverse.
  void normalize(FeatureSeq& f) const;
  void denormalize(FeatureSeq& f) const;
  void normalize_rows(float* rows, int64_t num_rows) const;
  void denormalize_rows(float* rows, int64_t num_rows) const;

  // Throws std::runtime_error "<where>: entry d has a non-finite mean or a std that is not > 0" (every loader
  // calls it: normalising divides by std).
  void check(const std::string& where) const;

  // JSON: {"format": "ego4o-feature-stats", "version": 1, "dim": 263, "std_pooling": ..., "mean": [...],
  // "std": [...]}. Floats are written with enough digits to read back bit-identically.
  void save_json(const std::string& path) const;
  static FeatureStats load_json(const std::string& path);
  // Raw: 263 little-endian float32 means, then 263 stds (2104 bytes).
  void save_raw(const std::string& path) const;
  static FeatureStats load_raw(const std::string& path);
  // HumanML3D's Mean.npy / Std.npy pair ((263,) float32).
  static FeatureStats load_npy(const std::string& mean_path, const std::string& std_path);
};

// Streaming computation over many sequences (e.g. every training window): the mean and the population std
// (numpy's ddof = 0) over all rows, then each of the 7 groups of kStdGroups gets the mean of its per-dim stds,
// as cal_mean_variance does. No feat_bias (conventions.md). Sequences with a NaN or inf are skipped with a
// warning (cal_mean_variance skips NaN files). A group whose pooled std is 0 gets std 1 (and a warning), so
// normalising never divides by zero.
class StatsAccumulator {
 public:
  void add(const FeatureSeq& f);
  int64_t rows() const { return count_; }
  int64_t skipped_sequences() const { return skipped_; }
  // Throws std::runtime_error when no row was added.
  FeatureStats finish() const;

 private:
  int64_t count_ = 0;
  int64_t skipped_ = 0;
  std::array<double, kFeatureDim> mean_{};
  std::array<double, kFeatureDim> m2_{};  // Welford: sum of squared deviations
};

FeatureStats compute_stats(const std::vector<FeatureSeq>& sequences);

}  // namespace ego4o::features
