// IMU tokens: every 4 calibrated frames -> one 36-float token per slot.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>

#include "pipeline/core/imu_location.h"
#include "pipeline/core/rotation.h"
#include "pipeline/core/token_layout.h"
#include "pipeline/stream/calibration.h"

namespace ego4o::stream {

// conventions.md "Tokens" (core/token_layout.h): per 4-frame step and slot, 4 frames x (acc 3 + rot 6) = 36
// values, frame-major. Rot is the first two ROWS of R_world_bone (core::to_6d_rows, the Ego4o encoder's
// convention); acc is the free acceleration in the model world divided by 30. Slots: 0 root (never an IMU,
// always zeros), 1 H, 2 LW, 3 RW, 4 LP, 5 RP (slot = location + 1).
using core::kFramesPerToken;
using core::kTokenValues;
using core::kValuesPerFrame;
constexpr int kStepValues = core::kNumSlots * kTokenValues;  // 216: one step, all slots

struct TokenizerConfig {
  double acc_scale = 1.0 / core::kModelAccScale;  // conventions.md "IMUs": the encoder input divides by 30
  void validate() const;                          // throws std::invalid_argument naming the field
};

// One token step: the six slot tokens of frames [4 * step, 4 * step + 3].
struct TokenStep {
  int64_t step = 0;                // = first frame index / 4 (frame grid, so live and replay agree)
  int64_t t_ns = 0;                // time of the step's last frame
  int64_t newest_sample_t_ns = 0;  // newest raw sample behind it (latency accounting)
  core::ImuMask present = 0;       // bit i: location i (slot i + 1) present in all 4 frames
  // Counts the calibrations before this step (the runtime stamps it). Each calibration defines a new model
  // world (the subject faces +Z again), so an estimator that carries a heading and root from step to step
  // starts over when it changes.
  uint32_t world_epoch = 0;
  std::array<float, kStepValues> values{};  // [6 slots][36]

  std::span<const float, kTokenValues> slot(int s) const {
    return std::span<const float, kTokenValues>(values.data() + s * kTokenValues, kTokenValues);
  }
};

// Rotates a step's IMU values into another world frame: acc' = R acc and R_world_bone' = R R_world_bone
// (the 6D rows are completed to a matrix by the cross product first). Zero slots stay zero.
// This is the per-window alignment's operation on IMU inputs (conventions.md "Windows"): the model was
// trained on windows turned so that the body faced +Z at their first frame, and the estimator turns
// each live window the same way.
void rotate_step(std::span<float, kStepValues> values, const core::Mat3& R_new_world);

struct TokenizerStats {
  uint64_t frames = 0;
  uint64_t steps = 0;
  uint64_t frames_discarded = 0;  // frames of incomplete steps (start, or frames skipped upstream)
};

// Fed with every calibrated frame in order. A slot is present in a step only when its sensor is
// present in all 4 frames; otherwise its whole token is zeros, whatever its inputs held (an absent
// sensor is zero acceleration and an all-zero rotation, conventions.md "Missing sensors"). Steps
// are aligned to the frame grid: step s holds frames 4s..4s+3; a step missing any frame is dropped.
class Tokenizer {
 public:
  explicit Tokenizer(TokenizerConfig cfg = {});

  // Returns the finished step when `f` completes one.
  std::optional<TokenStep> push(const CalibratedFrame& f);
  void reset();  // drops the partial step

  const TokenizerStats& stats() const { return stats_; }
  const TokenizerConfig& config() const { return cfg_; }

 private:
  TokenizerConfig cfg_;
  std::array<CalibratedFrame, kFramesPerToken> pending_{};
  int pending_count_ = 0;
  int64_t pending_step_ = 0;
  TokenizerStats stats_;
};

}  // namespace ego4o::stream
