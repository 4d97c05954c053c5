// The libtorch pose estimator of the daemon: token steps -> the capture model over a sliding window -> poses.
#pragma once

#include <deque>
#include <map>
#include <memory>

#include "pipeline/stream/estimator.h"

namespace ego4o::capture {
struct CaptureModel;
}

namespace ego4o::daemon {

// Per new token step: the last `window_tokens` steps (fewer while the stream starts) are turned back into
// the dataset's IMU layout, aligned like a training window (yaw so that the body's facing at the window's
// first frame points to +Z, root at x = z = 0, conventions.md "Motion features"), run through the encoder
// (argmax codes) and the frozen decoder, and the newest 4 frames are put back into the world. The facing
// and root of the window's first frame come from this estimator's own earlier output; before any exists,
// calibration's heading (the subject faced +Z) and the origin are used. Deterministic given the steps, so
// a replay reproduces a live run. The model is shared and read-only; the window and history are this
// object's own.
class CaptureEstimator final : public stream::PoseEstimator {
 public:
  CaptureEstimator(std::shared_ptr<capture::CaptureModel> model, stream::EstimatorSpec spec);
  ~CaptureEstimator() override;
  std::string name() const override { return "capture"; }
  void warm_up() override;
  std::vector<stream::PoseFrame> push_step(const stream::TokenStep& step) override;
  void reset() override;

 private:
  struct FrameState {
    double facing_yaw_rad = 0;  // heading of the body (from hips and shoulders), world frame
    core::Vec3 root_m = core::Vec3::Zero();
  };
  std::shared_ptr<capture::CaptureModel> model_;
  stream::EstimatorSpec spec_;
  std::deque<stream::TokenStep> steps_;
  std::map<int64_t, FrameState> history_;  // by frame index, pruned to the window
};

std::unique_ptr<stream::PoseEstimator> make_capture_estimator(const stream::EstimatorSpec& spec);

// Facing yaw of a pose from hips and shoulders (HumanML3D's correct-order facing), rad; 0 = facing +Z.
double facing_yaw(const std::array<core::Vec3, core::kBodyJoints>& p);

// SMPL-22 local rotations from joint positions by swing-only inverse kinematics against the SMPL rest
// pose (no twist: positions do not carry it); the pelvis takes the facing yaw.
std::array<core::Quat, core::kBodyJoints> local_rotations_from_joints(const std::array<core::Vec3, core::kBodyJoints>& p);

}  // namespace ego4o::daemon
