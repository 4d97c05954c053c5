// The 6-part split of the 263-d features: index lists, split and merge.
#include "pipeline/features/layout.h"

#include <stdexcept>
#include <string>

namespace ego4o::features {

const std::array<std::vector<int>, kNumParts> kPartJoints = {{
    {0},                // root
    {3, 6, 9, 12, 15},  // head with the spine chain
    {13, 16, 18, 20},   // left arm
    {14, 17, 19, 21},   // right arm
    {1, 4, 7, 10},      // left leg (+ contacts 259, 260)
    {2, 5, 8, 11},      // right leg (+ contacts 261, 262)
}};

namespace {

std::array<std::vector<int>, kNumParts> build_part_indices() {
  std::array<std::vector<int>, kNumParts> parts;
  parts[kPartRoot] = {0, 1, 2, 3, vel_index(0), vel_index(0) + 1, vel_index(0) + 2};
  for (int p = 1; p < kNumParts; ++p) {
    for (int j : kPartJoints[p]) {
      for (int k = 0; k < 3; ++k) parts[p].push_back(ric_index(j) + k);
      for (int k = 0; k < 6; ++k) parts[p].push_back(rot_index(j) + k);
      for (int k = 0; k < 3; ++k) parts[p].push_back(vel_index(j) + k);
    }
  }
  parts[kPartLeftLeg].insert(parts[kPartLeftLeg].end(), {kContactBegin, kContactBegin + 1});
  parts[kPartRightLeg].insert(parts[kPartRightLeg].end(), {kContactBegin + 2, kContactBegin + 3});
  return parts;
}

}  // namespace

const std::vector<int>& part_indices(int part) {
  static const auto parts = build_part_indices();
  if (part < 0 || part >= kNumParts) throw std::out_of_range("part_indices: part " + std::to_string(part));
  return parts[part];
}

std::array<std::vector<float>, kNumParts> split_parts(const FeatureSeq& features) {
  std::array<std::vector<float>, kNumParts> out;
  for (int p = 0; p < kNumParts; ++p) {
    const auto& idx = part_indices(p);
    auto& dst = out[p];
    dst.resize(static_cast<size_t>(features.rows) * idx.size());
    for (int t = 0; t < features.rows; ++t) {
      const float* src = features.row(t);
      float* d = dst.data() + static_cast<size_t>(t) * idx.size();
      for (size_t i = 0; i < idx.size(); ++i) d[i] = src[idx[i]];
    }
  }
  return out;
}

FeatureSeq merge_parts(const std::array<std::vector<float>, kNumParts>& parts, int rows) {
  FeatureSeq out(rows);
  for (int p = 0; p < kNumParts; ++p) {
    const auto& idx = part_indices(p);
    if (parts[p].size() != static_cast<size_t>(rows) * idx.size())
      throw std::invalid_argument("merge_parts: part " + std::to_string(p) + " has " + std::to_string(parts[p].size()) +
                                  " values, expected " + std::to_string(rows) + " x " + std::to_string(idx.size()));
    for (int t = 0; t < rows; ++t) {
      const float* s = parts[p].data() + static_cast<size_t>(t) * idx.size();
      float* d = out.row(t);
      for (size_t i = 0; i < idx.size(); ++i) d[idx[i]] = s[i];
    }
  }
  return out;
}

}  // namespace ego4o::features
