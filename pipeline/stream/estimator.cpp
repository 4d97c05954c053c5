// The PoseEstimator base and the model-free KinematicEstimator (rest pose, sensor bones follow the IMUs).
#include "pipeline/stream/estimator.h"

#include <bit>
#include <utility>

namespace ego4o::stream {

PoseEstimator::~PoseEstimator() = default;

core::Mat3 step_bone_rotation(const TokenStep& step, core::ImuLocation loc, int k) {
  if ((step.present & (1u << core::index_of(loc))) == 0) return core::Mat3::Zero();
  const auto slot = step.slot(core::slot_of(loc));
  core::Sixd d{};
  for (int i = 0; i < 6; ++i) d[i] = static_cast<double>(slot[k * kValuesPerFrame + 3 + i]);
  return core::from_6d_rows(d);
}

KinematicEstimator::KinematicEstimator(EstimatorSpec spec)
    : spec_(std::move(spec)),
      rest_offsets_(core::smpl_rest_offsets(core::kBodyJoints)),
      parents_(core::smpl_parents(core::kBodyJoints)),
      pelvis_rest_m_(core::smpl_rest_positions(core::kBodyJoints)[0]) {}

PoseFrame KinematicEstimator::frame_of(const TokenStep& step, int k) const {
  std::vector<core::Mat3> R_world(core::kBodyJoints, core::Mat3::Identity());
  std::array<bool, core::kBodyJoints> driven{};
  for (int l = 0; l < core::kNumImuLocations; ++l) {
    const auto loc = static_cast<core::ImuLocation>(l);
    if ((step.present & (1u << l)) == 0) continue;
    const int j = core::kImuBoneJoint[l];
    R_world[j] = step_bone_rotation(step, loc, k);
    driven[j] = true;
  }
  // parents_[j] < j: one pass propagates each driven bone to its undriven descendants.
  for (int j = 1; j < core::kBodyJoints; ++j) {
    if (!driven[j]) R_world[j] = R_world[parents_[j]];
  }
  const auto local = core::global_to_local(R_world, parents_);
  const auto fk = core::forward_kinematics(local, pelvis_rest_m_, rest_offsets_, parents_);

  PoseFrame f;
  f.t_ns = step.newest_sample_t_ns;
  f.frame_index = step.step * kFramesPerToken + k;
  for (int j = 0; j < core::kBodyJoints; ++j) {
    f.p_world_m[j] = fk.p_world_m[j];
    f.q_local[j] = core::matrix_to_quat(local[j]);
  }
  f.root_m = fk.p_world_m[0];
  f.active = step.present;
  f.confidence = static_cast<float>(std::popcount(step.present & core::kAllImus)) / core::kNumImuLocations;
  return f;
}

std::vector<PoseFrame> KinematicEstimator::push_step(const TokenStep& step) {
  std::vector<PoseFrame> out;
  out.reserve(kFramesPerToken);
  for (int k = 0; k < kFramesPerToken; ++k) out.push_back(frame_of(step, k));
  return out;
}

}  // namespace ego4o::stream
