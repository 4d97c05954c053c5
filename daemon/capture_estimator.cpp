// The libtorch pose estimator: a sliding window of IMU tokens through the capture model.
#include "daemon/capture_estimator.h"

#include <torch/torch.h>

#include <Eigen/SVD>
#include <cmath>
#include <optional>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "pipeline/capture/capture_model.h"
#include "pipeline/core/token_layout.h"
#include "pipeline/model/recover.h"
#include "pipeline/model/threads.h"

namespace ego4o::daemon {

namespace {

constexpr int kFramesPerStep = core::kFramesPerToken;
constexpr int kValuesPerFrame = core::kValuesPerFrame;                 // acc 3 + 6D rows 6, per slot (tokenizer layout)
constexpr float kAccScale = static_cast<float>(core::kModelAccScale);  // the token holds acc / 30

// The rotation R that best takes the directions a_i onto b_i (least squares, Kabsch), or nullopt when they
// do not fix it (fewer than two independent directions).
std::optional<core::Mat3> fit_rotation(const std::vector<core::Vec3>& a, const std::vector<core::Vec3>& b) {
  core::Mat3 M = core::Mat3::Zero();
  for (size_t i = 0; i < a.size(); ++i) M += b[i] * a[i].transpose();
  const Eigen::JacobiSVD<core::Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const auto& s = svd.singularValues();
  if (!(s(1) > 1e-6 * s(0))) return std::nullopt;
  core::Mat3 D = core::Mat3::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return core::Mat3(svd.matrixU() * D * svd.matrixV().transpose());
}

}  // namespace

double facing_yaw(const std::array<core::Vec3, core::kBodyJoints>& p) {
  const core::Vec3 across = (p[core::kRHip] - p[core::kLHip]) + (p[core::kRShoulder] - p[core::kLShoulder]);
  const core::Vec3 fwd = core::Vec3::UnitY().cross(across);
  if (fwd.norm() < 1e-9) return 0.0;
  return std::atan2(fwd.x(), fwd.z());
}

std::array<core::Quat, core::kBodyJoints> local_rotations_from_joints(
    const std::array<core::Vec3, core::kBodyJoints>& p) {
  std::array<std::vector<int>, core::kBodyJoints> children;
  for (int j = 1; j < core::kBodyJoints; ++j) children[core::kSmplParents[j]].push_back(j);
  std::array<core::Mat3, core::kBodyJoints> G;
  // Each bone is aimed from where forward kinematics on the rest skeleton puts its joint, not from the
  // model's position of it: the rest skeleton's shape (its pelvis and shoulder girdle) differs from the
  // training data's, and aimed this way that difference does not carry down the limbs.
  std::array<core::Vec3, core::kBodyJoints> fk;
  fk[0] = p[0];
  for (int j = 0; j < core::kBodyJoints; ++j) {
    const core::Mat3 G_parent = j == 0 ? core::Mat3::Identity() : G[core::kSmplParents[j]];
    std::vector<core::Vec3> rest, now;
    for (const int c : children[j]) {
      const core::Vec3 d = p[c] - fk[j];
      if (d.norm() < 1e-9) continue;
      rest.push_back(core::kSmplRestOffsets[c].normalized());
      now.push_back(d.normalized());
    }
    if (now.empty()) {
      G[j] = G_parent;  // a leaf: nothing to aim at
    } else if (now.size() == 1) {
      // One child fixes the swing only: the rest bone as the parent carries it, swung onto the predicted one.
      G[j] = core::quat_to_matrix(core::quat_between(G_parent * rest[0], now[0])) * G_parent;
    } else if (const auto R = fit_rotation(rest, now)) {
      G[j] = *R;  // the pelvis (hips, spine) and the upper spine (neck, collars): the best fit to all of them
    } else {
      G[j] = j == 0 ? core::rot_y(facing_yaw(p)) : G_parent;
    }
    for (const int c : children[j]) fk[c] = fk[j] + G[j] * core::kSmplRestOffsets[c];
  }
  std::array<core::Quat, core::kBodyJoints> q;
  q[0] = core::matrix_to_quat(G[0]);
  for (int j = 1; j < core::kBodyJoints; ++j) {
    q[j] = core::matrix_to_quat(G[core::kSmplParents[j]].transpose() * G[j]);
  }
  return q;
}

void continue_root_path(const at::Tensor& features, double heading_prev_rad, const core::Vec3& root_prev_m,
                        std::array<std::array<core::Vec3, core::kBodyJoints>, 4>& joints_world,
                        std::array<double, 4>& heading_rad) {
  TORCH_CHECK(features.dim() == 2 && features.size(0) == kFramesPerStep + 1 && features.size(1) == 263,
              "continue_root_path: expected [5, 263] features, got ", features.sizes());
  const auto feats = features.to(torch::kDouble).contiguous();
  auto fa = feats.accessor<double, 2>();
  double h = heading_prev_rad;
  core::Vec3 root = root_prev_m;
  for (int k = 0; k < kFramesPerStep; ++k) {
    const int r = k + 1;  // row of this frame; row r - 1 holds the velocities into it
    // recover_from_ric: feature 0 is half the yaw increment; the root moves by frame r-1's planar
    // velocity expressed in frame r's heading.
    h -= 2.0 * fa[r - 1][0];
    const core::Mat3 Ry = core::rot_y(h);
    const core::Vec3 step_xz = Ry * core::Vec3(fa[r - 1][1], 0.0, fa[r - 1][2]);
    root = core::Vec3(root.x() + step_xz.x(), fa[r][3], root.z() + step_xz.z());
    joints_world[k][0] = root;
    for (int j = 1; j < core::kBodyJoints; ++j) {
      const int c = 4 + 3 * (j - 1);
      joints_world[k][j] = Ry * core::Vec3(fa[r][c], fa[r][c + 1], fa[r][c + 2]) + core::Vec3(root.x(), 0.0, root.z());
    }
    heading_rad[k] = h;
  }
}

CaptureEstimator::CaptureEstimator(std::shared_ptr<capture::CaptureModel> model, stream::EstimatorSpec spec)
    : model_(std::move(model)), spec_(std::move(spec)) {
  if (model_->kind != capture::CaptureKind::kEncoder) {
    throw std::runtime_error(spec_.model_dir + ": the daemon streams with an encoder model, not a " +
                             capture::to_string(model_->kind));
  }
  decoding_ = capture::parse_code_decoding(spec_.decoding);
  // Velocities, the window's length in seconds and the decoder's time scale are all per frame: a model
  // streamed at another rate than it was trained at runs, and is wrong everywhere.
  const auto& training = model_->info.is_object() ? model_->info.value("training", nlohmann::json{}) : nlohmann::json{};
  if (training.is_object() && training.contains("fps") && training["fps"].is_number()) {
    const double fps = training["fps"].get<double>();
    if (std::abs(fps - spec_.frame_rate_hz) > 1e-6) {
      throw std::runtime_error("stream.model_rate_hz " + std::to_string(spec_.frame_rate_hz) + ": the model in " +
                               spec_.model_dir + " was trained at " + fmt::format("{:g}", fps) +
                               " fps; stream it at that rate");
    }
  }
  if (spec_.window_tokens > model_->encoder_config.max_token_steps) {
    throw std::runtime_error("stream.window_tokens " + std::to_string(spec_.window_tokens) + ": the model in " +
                             spec_.model_dir + " takes at most " +
                             std::to_string(model_->encoder_config.max_token_steps) + " token steps");
  }
}

CaptureEstimator::~CaptureEstimator() = default;

void CaptureEstimator::reset() {
  steps_.clear();
  history_.clear();
  anchor_ = {};
}

void CaptureEstimator::warm_up() {
  torch::InferenceMode guard;
  const int frames = spec_.window_tokens * kFramesPerStep;
  (void)capture::predict_features(*model_, torch::zeros({1, frames, 5, 12}), torch::ones({1, frames, 5}));
}

std::vector<stream::PoseFrame> CaptureEstimator::push_step(const stream::TokenStep& step) {
  torch::InferenceMode guard;
  if (!steps_.empty() && step.world_epoch != steps_.back().world_epoch) {
    reset();  // a new calibration: a new world, where the subject faced +Z at the origin again
  } else if (!steps_.empty() && step.step != steps_.back().step + 1) {
    // Steps were lost (a full inference queue, a replay with a hole): the window starts over, from where
    // the body was last seen rather than from the calibration pose, so a client sees a pause, not a jump
    // back to the origin facing +Z.
    if (!history_.empty()) anchor_ = history_.rbegin()->second;
    steps_.clear();
    history_.clear();
  }
  steps_.push_back(step);
  while (static_cast<int>(steps_.size()) > spec_.window_tokens) steps_.pop_front();

  const int n = static_cast<int>(steps_.size());
  const int frames = n * kFramesPerStep;
  const int64_t f0 = steps_.front().step * kFramesPerStep;
  FrameState start = anchor_;
  if (auto it = history_.find(f0); it != history_.end()) start = it->second;
  const core::Mat3 R_aligned_world = core::rot_y(-start.facing_yaw_rad);

  // Tokens back to the dataset's IMU layout (acc, R row-major), rotated into the aligned frame.
  auto imu = torch::zeros({1, frames, 5, 12});
  auto active = torch::zeros({1, frames, 5});
  auto imu_a = imu.accessor<float, 4>();
  auto act_a = active.accessor<float, 3>();
  for (int s = 0; s < n; ++s) {
    stream::TokenStep st = steps_[s];
    stream::rotate_step(st.values, R_aligned_world);
    for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
      if (!(st.present & (1u << loc))) continue;
      const auto slot = st.slot(loc + 1);
      for (int k = 0; k < kFramesPerStep; ++k) {
        const float* v = slot.data() + k * kValuesPerFrame;
        const core::Mat3 R = core::from_6d_rows({v[3], v[4], v[5], v[6], v[7], v[8]});
        const int f = s * kFramesPerStep + k;
        for (int i = 0; i < 3; ++i) imu_a[0][f][loc][i] = kAccScale * v[i];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) imu_a[0][f][loc][3 + 3 * r + c] = static_cast<float>(R(r, c));
        act_a[0][f][loc] = 1.0f;
      }
    }
  }

  std::array<Joints, kFramesPerStep> joints{};
  std::array<double, kFramesPerStep> heading{};
  const int64_t first_new = step.step * kFramesPerStep;
  const auto prev = history_.find(first_new - 1);
  if (spec_.incremental && n >= 2 && prev != history_.end()) {
    // The newest 4 frames and the one before them; heading and root continue from that frame's.
    const auto tail = capture::predict_features_tail(*model_, imu, active, kFramesPerStep + 1, decoding_);
    continue_root_path((tail * model_->std + model_->mean).squeeze(0), prev->second.ric_heading_rad,
                       prev->second.root_m, joints, heading);
  } else {
    const auto feats = capture::predict_features(*model_, imu, active, decoding_);
    const auto denorm = (feats * model_->std + model_->mean);
    const auto jt = model::recover_from_ric(denorm).squeeze(0).contiguous();
    auto j_a = jt.accessor<float, 3>();
    // The root yaw angle a_t (quaternion half angle) of recover_from_ric: a_t = sum_{k<t} feature0_k.
    const auto omega = denorm.squeeze(0).select(-1, 0).to(torch::kDouble).contiguous();
    auto w_a = omega.accessor<double, 1>();
    double a = 0.0;
    const core::Mat3 R_world_aligned = R_aligned_world.transpose();
    const core::Vec3 offset(start.root_m.x(), 0.0, start.root_m.z());
    for (int f = 0; f < frames; ++f) {
      if (f > 0) a += w_a[f - 1];
      const int k = f - (frames - kFramesPerStep);
      if (k < 0) continue;
      for (int j = 0; j < core::kBodyJoints; ++j) {
        const core::Vec3 p(j_a[f][j][0], j_a[f][j][1], j_a[f][j][2]);
        joints[k][j] = R_world_aligned * p + offset;
      }
      heading[k] = start.facing_yaw_rad - 2.0 * a;
    }
  }
  return emit(step, joints, heading);
}

std::vector<stream::PoseFrame> CaptureEstimator::emit(const stream::TokenStep& step,
                                                      const std::array<Joints, kFramesPerStep>& joints,
                                                      const std::array<double, kFramesPerStep>& heading) {
  std::vector<stream::PoseFrame> out;
  for (int k = 0; k < kFramesPerStep; ++k) {
    stream::PoseFrame pf;
    pf.frame_index = step.step * kFramesPerStep + k;
    pf.t_ns = step.newest_sample_t_ns;
    pf.p_world_m = joints[k];
    pf.root_m = pf.p_world_m[0];
    pf.q_local = local_rotations_from_joints(pf.p_world_m);
    pf.active = step.present;
    pf.confidence = 0.0f;  // the model gives none
    history_[pf.frame_index] = {facing_yaw(pf.p_world_m), pf.root_m, heading[k]};
    out.push_back(pf);
  }
  // Keep only what a later window can start at (and the frame before the next step).
  const int64_t oldest_needed = (step.step - spec_.window_tokens + 2) * kFramesPerStep;
  history_.erase(history_.begin(), history_.lower_bound(std::min<int64_t>(oldest_needed, step.step * kFramesPerStep)));
  return out;
}

std::unique_ptr<stream::PoseEstimator> make_capture_estimator(const stream::EstimatorSpec& spec) {
  model::set_compute_threads(std::max(1, spec.threads));
  auto model = capture::load_capture_model(spec.model_dir);
  return std::make_unique<CaptureEstimator>(std::move(model), spec);
}

}  // namespace ego4o::daemon
