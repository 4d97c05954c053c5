// Feature statistics: streaming mean/std with HumanML3D's per-group std pooling, JSON/raw/npy I/O.
#include "pipeline/features/stats.h"

#include <spdlog/spdlog.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "pipeline/core/npy.h"

namespace ego4o::features {

namespace {

constexpr const char* kFormat = "ego4o-feature-stats";

std::runtime_error file_error(const std::string& path, const std::string& why) {
  return std::runtime_error(path + ": " + why);
}

}  // namespace

void FeatureStats::check(const std::string& where) const {
  for (int d = 0; d < kFeatureDim; ++d)
    if (!(std[d] > 0.f) || !std::isfinite(std[d]) || !std::isfinite(mean[d]))
      throw file_error(where, "entry " + std::to_string(d) + " has a non-finite mean or a std that is not > 0");
}

void FeatureStats::normalize_rows(float* rows, int64_t num_rows) const {
  std::array<float, kFeatureDim> inv{};
  for (int d = 0; d < kFeatureDim; ++d) inv[d] = 1.f / std[d];
  for (int64_t t = 0; t < num_rows; ++t) {
    float* r = rows + t * kFeatureDim;
    for (int d = 0; d < kFeatureDim; ++d) r[d] = (r[d] - mean[d]) * inv[d];
  }
}

void FeatureStats::denormalize_rows(float* rows, int64_t num_rows) const {
  for (int64_t t = 0; t < num_rows; ++t) {
    float* r = rows + t * kFeatureDim;
    for (int d = 0; d < kFeatureDim; ++d) r[d] = r[d] * std[d] + mean[d];
  }
}

void FeatureStats::normalize(FeatureSeq& f) const { normalize_rows(f.data.data(), f.rows); }
void FeatureStats::denormalize(FeatureSeq& f) const { denormalize_rows(f.data.data(), f.rows); }

void FeatureStats::save_json(const std::string& path) const {
  nlohmann::json j;
  j["format"] = kFormat;
  j["version"] = 1;
  j["dim"] = kFeatureDim;
  j["std_pooling"] = "humanml3d 7 groups [0,1) [1,3) [3,4) [4,67) [67,193) [193,259) [259,263); no feat_bias";
  j["mean"] = std::vector<float>(mean.begin(), mean.end());
  j["std"] = std::vector<float>(std.begin(), std.end());
  std::ofstream out(path);
  if (!out) throw file_error(path, "cannot write");
  out << j.dump(1) << "\n";
  if (!out) throw file_error(path, "write failed");
}

FeatureStats FeatureStats::load_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw file_error(path, "cannot open");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {  // also out_of_range: a number like 1e400
    throw file_error(path, std::string("invalid JSON: ") + e.what());
  }
  if (!j.is_object() || j.value("format", std::string()) != kFormat)
    throw file_error(path, std::string("not an ") + kFormat + " file (key \"format\")");
  FeatureStats s;
  for (const char* key : {"mean", "std"}) {
    if (!j.contains(key) || !j[key].is_array() || j[key].size() != static_cast<size_t>(kFeatureDim))
      throw file_error(path, std::string("key \"") + key + "\" must be an array of 263 numbers");
    auto& dst = std::string(key) == "mean" ? s.mean : s.std;
    for (int d = 0; d < kFeatureDim; ++d) {
      if (!j[key][d].is_number())
        throw file_error(path, std::string("key \"") + key + "\"[" + std::to_string(d) + "] is not a number");
      dst[d] = j[key][d].get<float>();
    }
  }
  s.check(path);
  return s;
}

void FeatureStats::save_raw(const std::string& path) const {
  static_assert(std::endian::native == std::endian::little, "raw stats are little-endian float32");
  std::ofstream out(path, std::ios::binary);
  if (!out) throw file_error(path, "cannot write");
  out.write(reinterpret_cast<const char*>(mean.data()), sizeof(float) * kFeatureDim);
  out.write(reinterpret_cast<const char*>(std.data()), sizeof(float) * kFeatureDim);
  if (!out) throw file_error(path, "write failed");
}

FeatureStats FeatureStats::load_raw(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw file_error(path, "cannot open");
  const auto size = static_cast<int64_t>(in.tellg());
  constexpr int64_t kExpected = 2 * kFeatureDim * sizeof(float);
  if (size != kExpected)
    throw file_error(path, "has " + std::to_string(size) + " bytes, expected " + std::to_string(kExpected) +
                               " (263 float32 means then 263 stds)");
  in.seekg(0);
  FeatureStats s;
  in.read(reinterpret_cast<char*>(s.mean.data()), sizeof(float) * kFeatureDim);
  in.read(reinterpret_cast<char*>(s.std.data()), sizeof(float) * kFeatureDim);
  if (!in) throw file_error(path, "read failed");
  s.check(path);
  return s;
}

FeatureStats FeatureStats::load_npy(const std::string& mean_path, const std::string& std_path) {
  FeatureStats s;
  const auto m = core::read_npy(mean_path);
  const auto d = core::read_npy(std_path);
  if (m.size() != kFeatureDim) throw file_error(mean_path, "expected 263 values, got " + std::to_string(m.size()));
  if (d.size() != kFeatureDim) throw file_error(std_path, "expected 263 values, got " + std::to_string(d.size()));
  for (int i = 0; i < kFeatureDim; ++i) {
    s.mean[i] = static_cast<float>(m.data[i]);
    s.std[i] = static_cast<float>(d.data[i]);
  }
  s.check(std_path);
  return s;
}

void StatsAccumulator::add(const FeatureSeq& f) {
  for (float x : f.data)
    if (!std::isfinite(x)) {
      ++skipped_;
      spdlog::warn("features: skipping a sequence with a NaN/inf value in the statistics ({} skipped)", skipped_);
      return;
    }
  for (int t = 0; t < f.rows; ++t) {
    ++count_;
    const double inv_n = 1.0 / static_cast<double>(count_);
    const float* r = f.row(t);
    for (int d = 0; d < kFeatureDim; ++d) {
      const double delta = r[d] - mean_[d];
      mean_[d] += delta * inv_n;
      m2_[d] += delta * (r[d] - mean_[d]);
    }
  }
}

FeatureStats StatsAccumulator::finish() const {
  if (count_ == 0) throw std::runtime_error("feature statistics: no rows were added");
  FeatureStats s;
  std::array<double, kFeatureDim> sd{};
  for (int d = 0; d < kFeatureDim; ++d) {
    s.mean[d] = static_cast<float>(mean_[d]);
    sd[d] = std::sqrt(m2_[d] / static_cast<double>(count_));  // population std, numpy's default
  }
  for (const auto& g : kStdGroups) {
    double pooled = 0;
    for (int d = g.begin; d < g.end; ++d) pooled += sd[d];
    pooled /= (g.end - g.begin);
    if (!(pooled > 0)) {
      spdlog::warn("features: std of group [{},{}) is 0 over {} rows; using 1", g.begin, g.end, count_);
      pooled = 1.0;
    }
    for (int d = g.begin; d < g.end; ++d) s.std[d] = static_cast<float>(pooled);
  }
  return s;
}

FeatureStats compute_stats(const std::vector<FeatureSeq>& sequences) {
  StatsAccumulator acc;
  for (const auto& f : sequences) acc.add(f);
  return acc.finish();
}

}  // namespace ego4o::features
