// SMPL skeleton tables (smpl-skeleton.md) and forward kinematics.
#include "pipeline/core/skeleton.h"

#include <stdexcept>
#include <string>

namespace ego4o::core {

const std::array<std::string_view, kSmplJoints> kSmplJointNames = {
    "pelvis",     "left_hip",    "right_hip",    "spine1",      "left_knee",     "right_knee",
    "spine2",     "left_ankle",  "right_ankle",  "spine3",      "left_foot",     "right_foot",
    "neck",       "left_collar", "right_collar", "head",        "left_shoulder", "right_shoulder",
    "left_elbow", "right_elbow", "left_wrist",   "right_wrist", "left_hand",     "right_hand"};

const std::array<int, kSmplJoints> kSmplMirror = {0,  2,  1,  3,  5,  4,  6,  8,  7,  9,  11, 10,
                                                  12, 14, 13, 15, 17, 16, 19, 18, 21, 20, 23, 22};

const std::array<Vec3, kSmplJoints> kSmplRestOffsets = {
    Vec3(-0.00179506, -0.22333345, 0.02821913),  Vec3(0.06951974, -0.09140623, -0.00681534),
    Vec3(-0.06767048, -0.09052168, -0.00431982), Vec3(-0.00253286, 0.10896323, -0.02669631),
    Vec3(0.03427655, -0.37519860, -0.00449580),  Vec3(-0.03829005, -0.38256901, -0.00885003),
    Vec3(0.00548703, 0.13518043, 0.00109247),    Vec3(-0.01359570, -0.39796036, -0.04369333),
    Vec3(0.01577377, -0.39841465, -0.04231180),  Vec3(0.00145700, 0.05292223, 0.02542457),
    Vec3(0.02635814, -0.05579088, 0.11928840),   Vec3(-0.02537175, -0.04814396, 0.12334795),
    Vec3(-0.00277839, 0.21387036, -0.04285703),  Vec3(0.07884474, 0.12174930, -0.03408961),
    Vec3(-0.08175919, 0.11883283, -0.03861529),  Vec3(0.00515184, 0.06496961, 0.05134897),
    Vec3(0.09097693, 0.03046890, -0.00886815),   Vec3(-0.09601238, 0.03255117, -0.00914307),
    Vec3(0.25961225, -0.01277206, -0.02745644),  Vec3(-0.25374196, -0.01332922, -0.02140098),
    Vec3(0.24923363, 0.00898603, -0.00117092),   Vec3(-0.25529808, 0.00777229, -0.00555919),
    Vec3(0.08404218, -0.00816154, -0.01494537),  Vec3(-0.08462193, -0.00611726, -0.01031508)};

FkResult forward_kinematics(const std::vector<Mat3>& R_parent_joint, const Vec3& root_translation_m,
                            const std::vector<Vec3>& rest_offsets_m, const std::vector<int>& parents) {
  const size_t n = parents.size();
  if (R_parent_joint.size() != n || rest_offsets_m.size() != n) {
    throw std::invalid_argument("forward_kinematics: rotations, offsets and parents differ in size");
  }
  FkResult out;
  out.p_world_m.resize(n);
  out.R_world_bone.resize(n);
  for (size_t j = 0; j < n; ++j) {
    const int p = parents[j];
    if (p < 0) {
      out.R_world_bone[j] = R_parent_joint[j];
      out.p_world_m[j] = root_translation_m;
      continue;
    }
    if (p >= static_cast<int>(j)) throw std::invalid_argument("forward_kinematics: parents must precede children");
    out.R_world_bone[j] = out.R_world_bone[p] * R_parent_joint[j];
    out.p_world_m[j] = out.p_world_m[p] + out.R_world_bone[p] * rest_offsets_m[j];
  }
  return out;
}

std::vector<int> smpl_parents(int num_joints) {
  if (num_joints != kBodyJoints && num_joints != kSmplJoints) {
    throw std::invalid_argument("SMPL skeleton has 22 or 24 joints, not " + std::to_string(num_joints));
  }
  return {kSmplParents.begin(), kSmplParents.begin() + num_joints};
}

std::vector<Vec3> smpl_rest_offsets(int num_joints) {
  smpl_parents(num_joints);  // validates the count
  return {kSmplRestOffsets.begin(), kSmplRestOffsets.begin() + num_joints};
}

FkResult smpl_forward_kinematics(const std::vector<Mat3>& R_parent_joint, const Vec3& pelvis_world_m) {
  const int n = static_cast<int>(R_parent_joint.size());
  return forward_kinematics(R_parent_joint, pelvis_world_m, smpl_rest_offsets(n), smpl_parents(n));
}

std::vector<Vec3> smpl_rest_positions(int num_joints) {
  std::vector<Mat3> I(num_joints, Mat3::Identity());
  auto fk = forward_kinematics(I, kSmplRestOffsets[0], smpl_rest_offsets(num_joints), smpl_parents(num_joints));
  double min_y = 1e9;
  for (const auto& p : fk.p_world_m) min_y = std::min(min_y, p.y());
  for (auto& p : fk.p_world_m) p.y() -= min_y;
  return fk.p_world_m;
}

std::vector<Mat3> global_to_local(const std::vector<Mat3>& R_world_bone, const std::vector<int>& parents) {
  if (R_world_bone.size() != parents.size()) throw std::invalid_argument("global_to_local: size mismatch");
  std::vector<Mat3> local(parents.size());
  for (size_t j = 0; j < parents.size(); ++j) {
    local[j] = parents[j] < 0 ? R_world_bone[j] : Mat3(R_world_bone[parents[j]].transpose() * R_world_bone[j]);
  }
  return local;
}

}  // namespace ego4o::core
