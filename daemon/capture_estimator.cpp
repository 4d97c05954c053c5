// The libtorch pose estimator: a sliding window of IMU tokens through the capture model.
#include "daemon/capture_estimator.h"

#include <torch/torch.h>

#include <cmath>

#include "pipeline/capture/capture_model.h"
#include "pipeline/model/recover.h"

namespace ego4o::daemon {

namespace {

constexpr int kFramesPerStep = 4;
constexpr int kValuesPerFrame = 9;  // acc 3 + 6D rows 6, per slot (tokenizer layout)
constexpr float kAccScale = 30.0f;  // the token holds acc / 30 (conventions.md)

// Joints whose bone direction fixes their global rotation: joint -> the child it points at.
constexpr std::array<int, core::kBodyJoints> kPrimaryChild = {-1, 4, 5, 6, 7, 8, 9, 10, 11, 12, -1, -1,
                                                              15, 16, 17, -1, 18, 19, 20, 21, -1, -1};

}  // namespace

double facing_yaw(const std::array<core::Vec3, core::kBodyJoints>& p) {
  const core::Vec3 across = (p[core::kRHip] - p[core::kLHip]) + (p[core::kRShoulder] - p[core::kLShoulder]);
  const core::Vec3 fwd = core::Vec3::UnitY().cross(across);
  if (fwd.norm() < 1e-9) return 0.0;
  return std::atan2(fwd.x(), fwd.z());
}

std::array<core::Quat, core::kBodyJoints> local_rotations_from_joints(
    const std::array<core::Vec3, core::kBodyJoints>& p) {
  std::array<core::Mat3, core::kBodyJoints> G;
  G[0] = core::rot_y(facing_yaw(p));
  for (int j = 1; j < core::kBodyJoints; ++j) {
    const int parent = core::kSmplParents[j];
    const int c = kPrimaryChild[j];
    if (c < 0) {
      G[j] = G[parent];
      continue;
    }
    // The rest bone as the parent carries it, swung onto the predicted bone.
    const core::Vec3 rest = G[parent] * core::kSmplRestOffsets[c];
    const core::Vec3 now = p[c] - p[j];
    G[j] = core::quat_to_matrix(core::quat_between(rest, now)) * G[parent];
  }
  std::array<core::Quat, core::kBodyJoints> q;
  q[0] = core::matrix_to_quat(G[0]);
  for (int j = 1; j < core::kBodyJoints; ++j) {
    q[j] = core::matrix_to_quat(G[core::kSmplParents[j]].transpose() * G[j]);
  }
  return q;
}

CaptureEstimator::CaptureEstimator(std::shared_ptr<capture::CaptureModel> model, stream::EstimatorSpec spec)
    : model_(std::move(model)), spec_(std::move(spec)) {
  if (model_->kind != capture::CaptureKind::kEncoder) {
    throw std::runtime_error(spec_.model_dir + ": the daemon streams with an encoder model, not a " +
                             capture::to_string(model_->kind));
  }
}

CaptureEstimator::~CaptureEstimator() = default;

void CaptureEstimator::reset() {
  steps_.clear();
  history_.clear();
}

void CaptureEstimator::warm_up() {
  torch::InferenceMode guard;
  const int frames = spec_.window_tokens * kFramesPerStep;
  (void)capture::predict_features(*model_, torch::zeros({1, frames, 5, 12}), torch::ones({1, frames, 5}));
}

std::vector<stream::PoseFrame> CaptureEstimator::push_step(const stream::TokenStep& step) {
  torch::InferenceMode guard;
  if (!steps_.empty() && step.step != steps_.back().step + 1) reset();
  steps_.push_back(step);
  while (static_cast<int>(steps_.size()) > spec_.window_tokens) steps_.pop_front();

  const int n = static_cast<int>(steps_.size());
  const int frames = n * kFramesPerStep;
  const int64_t f0 = steps_.front().step * kFramesPerStep;
  FrameState start;
  if (auto it = history_.find(f0); it != history_.end()) start = it->second;
  const core::Mat3 R_aligned_world = core::rot_y(-start.facing_yaw_rad);

  // Tokens back to the dataset's IMU layout (acc, R row-major), rotated into the aligned frame.
  auto imu = torch::zeros({1, frames, 5, 12});
  auto active = torch::zeros({1, frames, 5});
  auto imu_a = imu.accessor<float, 4>();
  auto act_a = active.accessor<float, 3>();
  for (int s = 0; s < n; ++s) {
    const auto& st = steps_[s];
    for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
      if (!(st.present & (1u << loc))) continue;
      const auto slot = st.slot(loc + 1);
      for (int k = 0; k < kFramesPerStep; ++k) {
        const float* v = slot.data() + k * kValuesPerFrame;
        const core::Vec3 acc = kAccScale * core::Vec3(v[0], v[1], v[2]);
        const core::Mat3 R = core::from_6d_rows({v[3], v[4], v[5], v[6], v[7], v[8]});
        const core::Vec3 a2 = R_aligned_world * acc;
        const core::Mat3 R2 = R_aligned_world * R;
        const int f = s * kFramesPerStep + k;
        for (int i = 0; i < 3; ++i) imu_a[0][f][loc][i] = static_cast<float>(a2[i]);
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) imu_a[0][f][loc][3 + 3 * r + c] = static_cast<float>(R2(r, c));
        act_a[0][f][loc] = 1.0f;
      }
    }
  }
  const auto feats = capture::predict_features(*model_, imu, active);
  const auto joints = model::recover_from_ric(feats * model_->std + model_->mean).squeeze(0).contiguous();
  auto j_a = joints.accessor<float, 3>();

  const core::Mat3 R_world_aligned = R_aligned_world.transpose();
  const core::Vec3 offset(start.root_m.x(), 0.0, start.root_m.z());
  std::vector<stream::PoseFrame> out;
  for (int k = 0; k < kFramesPerStep; ++k) {
    const int f = frames - kFramesPerStep + k;
    stream::PoseFrame pf;
    pf.frame_index = step.step * kFramesPerStep + k;
    pf.t_ns = step.newest_sample_t_ns;
    for (int j = 0; j < core::kBodyJoints; ++j) {
      const core::Vec3 p(j_a[f][j][0], j_a[f][j][1], j_a[f][j][2]);
      pf.p_world_m[j] = R_world_aligned * p + offset;
    }
    pf.root_m = pf.p_world_m[0];
    pf.q_local = local_rotations_from_joints(pf.p_world_m);
    pf.active = step.present;
    pf.confidence = 0.0f;  // the model gives none
    history_[pf.frame_index] = {facing_yaw(pf.p_world_m), pf.root_m};
    out.push_back(pf);
  }
  // Keep only what a later window can start at.
  const int64_t oldest_needed = (step.step - spec_.window_tokens + 2) * kFramesPerStep;
  history_.erase(history_.begin(), history_.lower_bound(oldest_needed));
  return out;
}

std::unique_ptr<stream::PoseEstimator> make_capture_estimator(const stream::EstimatorSpec& spec) {
  torch::set_num_threads(std::max(1, spec.threads));
  auto model = capture::load_capture_model(spec.model_dir);
  return std::make_unique<CaptureEstimator>(std::move(model), spec);
}

}  // namespace ego4o::daemon
