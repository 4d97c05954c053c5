// The inference seam: token steps in, SMPL-22 pose frames out (PoseEstimator), and a model-free KinematicEstimator.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/core/imu_location.h"
#include "pipeline/core/rotation.h"
#include "pipeline/core/skeleton.h"
#include "pipeline/stream/tokenizer.h"

namespace ego4o::stream {

// One estimated body pose at one model frame (docs/PROTOCOL.md "Pose" is its wire form).
// World frame: the calibrated model world (Y up, floor y = 0, the subject faced +Z at calibration).
struct PoseFrame {
  int64_t t_ns = 0;         // host time of the newest raw sample behind this frame's token step
  int64_t frame_index = 0;  // model frame k on the resampler grid (frames 4s..4s+3 for step s)
  int64_t frame_t_ns = 0;   // grid time of frame k (filled by the runtime from the resampler grid)
  std::array<core::Vec3, core::kBodyJoints> p_world_m{};  // global positions of SMPL joints 0..21
  // SMPL-22 local rotations R_parent_joint; joint 0 is R_world_pelvis. The 24-joint wire form
  // copies the wrists' rotations to the hands at publish time.
  std::array<core::Quat, core::kBodyJoints> q_local{};
  core::Vec3 root_m = core::Vec3::Zero();  // pelvis position (= p_world_m[0])
  core::ImuMask active = 0;                // sensors that informed this frame
  float confidence = 0.0f;                 // [0, 1]; 0 = unknown
};

// What every estimator gets at construction (the daemon fills it from the config).
struct EstimatorSpec {
  std::string kind;        // "kinematic", "capture", ... (model.kind)
  std::string model_dir;   // model.dir (ignored by estimators that need no weights)
  int threads = 1;         // model.threads (intra-op threads; 1 measured fastest on 2 cores, docs/PERFORMANCE.md)
  int frame_rate_hz = 30;  // stream.model_rate_hz
  int window_tokens = 37;  // stream.window_tokens
  // model.incremental: per new token decode only what the newest frames depend on and continue the
  // root path from the last published frame; false recomputes the whole window (the naive reference
  // `ego4o bench stream` compares against).
  bool incremental = true;
  std::string decoding = "expected";  // model.decoding: argmax | expected (capture::CodeDecoding)
};

// Turns the token stream of one wearer into poses. Called from ONE thread (the daemon's inference
// thread) in step order; per-stream state (its token window, decoder caches) lives in the object,
// the loaded weights may be shared between objects (STYLE.md "whisper.cpp"). Implementations:
// KinematicEstimator (below, no model), the libtorch capture estimator (plugged in by daemon/).
class PoseEstimator {
 public:
  virtual ~PoseEstimator();
  virtual std::string name() const = 0;
  // Run once before the first step (e.g. one dummy forward), so the first live step is not slow.
  virtual void warm_up() {}
  // Feeds the next token step (steps arrive in order; a gap in `step.step` means steps were lost
  // upstream, and an estimator that keeps a window should treat it like reset()). Returns the
  // frames the step completes, normally its 4 frames 4s..4s+3 in order; an estimator may return
  // fewer (none while it fills its window, for example). The runtime publishes what it returns.
  // Must be deterministic given the sequence of steps since the last reset(), so that a replay
  // reproduces a live run bit for bit (conventions.md: argmax decoding).
  virtual std::vector<PoseFrame> push_step(const TokenStep& step) = 0;
  virtual void reset() = 0;  // forget the stream (a new wearer, or a gap)
};

// The model-free fallback (tests, and a daemon with no model): the SMPL neutral rest pose standing
// on the floor, pelvis fixed at its rest position, root orientation identity; each present
// sensor's bone (core::kImuBoneJoint) takes the calibrated orientation R_world_bone from the
// token, and its children follow rigidly; bones without a sensor keep their parent's global
// rotation (local identity). Deterministic and stateless; confidence = present sensors / 5.
class KinematicEstimator final : public PoseEstimator {
 public:
  explicit KinematicEstimator(EstimatorSpec spec = {});
  std::string name() const override { return "kinematic"; }
  std::vector<PoseFrame> push_step(const TokenStep& step) override;
  void reset() override {}

  // One frame of a step (k in [0, 4)): exposed for tests.
  PoseFrame frame_of(const TokenStep& step, int k) const;

 private:
  EstimatorSpec spec_;
  std::vector<core::Vec3> rest_offsets_;
  std::vector<int> parents_;
  core::Vec3 pelvis_rest_m_;
};

// Bone rotation of location `loc` in frame k of a step (decoded from the 6D rows of its token);
// the zero matrix when the slot is absent (conventions.md "Missing sensors").
core::Mat3 step_bone_rotation(const TokenStep& step, core::ImuLocation loc, int k);

}  // namespace ego4o::stream
