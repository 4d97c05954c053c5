// The libtorch pose estimator of the daemon: token steps -> the capture model over a sliding window -> poses.
#pragma once

#include <array>
#include <deque>
#include <map>
#include <memory>

#include <ATen/core/Tensor.h>

#include "pipeline/stream/estimator.h"

namespace ego4o::capture {
struct CaptureModel;
enum class CodeDecoding;  // pipeline/capture/capture_model.h
}  // namespace ego4o::capture

namespace ego4o::daemon {

// Per new token step: the last `window_tokens` steps (fewer while the stream starts) are turned back into
// the dataset's IMU layout, aligned like a training window (yaw so that the body's facing at the window's
// first frame points to +Z, root at x = z = 0, conventions.md "Motion features"), run through the encoder
// (argmax codes) and the frozen decoder, and the newest 4 frames are put back into the world. The facing
// of the window's first frame comes from this estimator's own earlier output; before any exists,
// calibration's heading (the subject faced +Z) and the origin are used. A new calibration
// (TokenStep::world_epoch) starts over from those; after lost steps the window starts over from the last
// frame published (its facing and root), so the body does not jump back to the origin.
//
// Incremental (spec.incremental, the default): the encoder sees the whole window, but the decoder only
// decodes the codes the newest 5 frames depend on (its receptive field, VqvaeConfig::
// decoder_context_codes), and the root path continues from the last published frame: the heading and
// root of frame t come from frame t-1's plus the decoded velocities (recover_from_ric's recursion), so
// consecutive poses never jump. Naive (false, and always for the first step after a start or a gap): the
// whole window is decoded and its root path integrated from the window's first frame. The local pose
// (ric features) of both is the same up to float rounding (tests/test_capture_estimator.cpp).
// Deterministic given the steps, so a replay reproduces a live run. The model is shared and read-only;
// the window and history are this object's own.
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
    // World yaw of the frame the features' ric positions live in (recover_from_ric's root rotation,
    // inverted, composed with the window alignment): p_world = R_y(heading) * ric + root.
    double ric_heading_rad = 0;
  };
  using Joints = std::array<core::Vec3, core::kBodyJoints>;
  // The newest 4 frames, world joints and their ric headings -> poses; records them in history_.
  std::vector<stream::PoseFrame> emit(const stream::TokenStep& step, const std::array<Joints, 4>& joints_world,
                                      const std::array<double, 4>& ric_heading_rad);
  std::shared_ptr<capture::CaptureModel> model_;
  stream::EstimatorSpec spec_;
  capture::CodeDecoding decoding_{};  // spec.decoding
  std::deque<stream::TokenStep> steps_;
  std::map<int64_t, FrameState> history_;  // by frame index, pruned to the window
  FrameState anchor_;  // where a window with no history starts: calibration's (default) or the last frame's
};

std::unique_ptr<stream::PoseEstimator> make_capture_estimator(const stream::EstimatorSpec& spec);

// The incremental root path (recover_from_ric's recursion, continued from a published frame): de-normalised
// features [5, 263] of the frame before the new 4 and of the new 4, that frame's ric heading (world yaw of its
// ric frame) and root -> the new frames' world joints and ric headings.
void continue_root_path(const at::Tensor& features, double heading_prev_rad, const core::Vec3& root_prev_m,
                        std::array<std::array<core::Vec3, core::kBodyJoints>, 4>& joints_world,
                        std::array<double, 4>& heading_rad);

// Facing yaw of a pose from hips and shoulders (HumanML3D's correct-order facing), rad; 0 = facing +Z.
double facing_yaw(const std::array<core::Vec3, core::kBodyJoints>& p);

// SMPL-22 local rotations from joint positions, against the SMPL rest pose: a joint with one child turns
// its bone onto the child by the shortest swing (no twist: positions do not carry it); the pelvis and the
// upper spine, which have three children, take the rotation that best fits all three (Kabsch). Each bone
// is aimed from its joint's forward-kinematics position, so a difference of shape between the rest
// skeleton and the positions does not carry down the chain. Forward kinematics of the result on the rest
// skeleton gives back positions made on that skeleton exactly; the model's own positions have bone
// lengths and a shoulder girdle of their own, which no rotation reproduces (docs/PROTOCOL.md "Pose").
std::array<core::Quat, core::kBodyJoints> local_rotations_from_joints(
    const std::array<core::Vec3, core::kBodyJoints>& p);

}  // namespace ego4o::daemon
