// Part split of the 263-d features, generated from the joint lists (ego4o-code.md §1).
#include "pipeline/model/vqvae_parts.h"

#include <stdexcept>
#include <string>

namespace ego4o::model {
namespace {

const std::array<std::vector<int>, kNumParts> kJoints = {{
    {0},
    {3, 6, 9, 12, 15},
    {13, 16, 18, 20},
    {14, 17, 19, 21},
    {1, 4, 7, 10},
    {2, 5, 8, 11},
}};

// Contacts (humanml3d.md §5): 259 L_ankle, 260 L_foot, 261 R_ankle, 262 R_foot.
const std::array<std::vector<int>, kNumParts> kContacts = {{{}, {}, {}, {}, {259, 260}, {261, 262}}};

std::vector<int> build(int part) {
  std::vector<int> idx;
  if (part == 0) {
    for (int i = 0; i < 4; ++i) idx.push_back(i);  // yaw velocity, root velocity x/z, root height
    for (int i = 0; i < 3; ++i) idx.push_back(vel_index(0) + i);
    return idx;
  }
  const auto& joints = kJoints[part];
  for (int j : joints)
    for (int i = 0; i < 3; ++i) idx.push_back(ric_index(j) + i);
  for (int j : joints)
    for (int i = 0; i < 6; ++i) idx.push_back(rot_index(j) + i);
  for (int j : joints)
    for (int i = 0; i < 3; ++i) idx.push_back(vel_index(j) + i);
  for (int c : kContacts[part]) idx.push_back(c);
  return idx;
}

void check_part(int part) {
  if (part < 0 || part >= kNumParts) throw std::out_of_range("VQ-VAE part " + std::to_string(part) + " out of range");
}

}  // namespace

const std::vector<int>& part_joints(int part) {
  check_part(part);
  return kJoints[part];
}

const std::vector<int>& part_feature_indices(int part) {
  check_part(part);
  static const std::array<std::vector<int>, kNumParts> table = {build(0), build(1), build(2),
                                                                build(3), build(4), build(5)};
  return table[part];
}

std::vector<int> part_dims() {
  std::vector<int> d;
  for (int p = 0; p < kNumParts; ++p) d.push_back(static_cast<int>(part_feature_indices(p).size()));
  return d;
}

}  // namespace ego4o::model
