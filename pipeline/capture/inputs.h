// Model inputs from raw IMU windows: the encoder's 6-slot tokens and the baseline's 60-d frames, absent sensors zeroed;
// the left/right mirror of a window and of predicted joints (test-time mirror averaging).
#pragma once

#include <ATen/core/Tensor.h>

#include <vector>

#include "pipeline/core/imu_location.h"
#include "pipeline/core/token_layout.h"

namespace ego4o::capture {

// Raw IMU layout of the dataset (dataset.h): [.., 5 locations (H, LW, RW, LP, RP), 12] with acc_world_mps2 (3)
// then R_world_sensor row-major (9).
constexpr int kImuValues = 12;
using core::kModelAccScale;  // the encoder and the baseline see acc / 30

// Tokens (conventions.md "Tokens", ego4o-code.md §2): one per 4-frame step and slot (0 root, always zero;
// slot = location + 1), 36 values frame-major: value f * 9 + c for frame f in 0..3 of the step and
//   c 0..2  acc_world / 30
//   c 3..8  the first two ROWS of R_world_sensor [m00, m01, m02, m10, m11, m12] (= raw values 3..8)
// The sequence the encoder builds from them: text at 0, image at 1, slot s of step t at 2 + 6 t + s.
using core::kFramesPerToken;
using core::kTokenValues;
using core::kValuesPerFrame;
constexpr int kLeadingTokens = 2;  // text, image
constexpr int token_value_index(int frame_in_step, int value) { return frame_in_step * kValuesPerFrame + value; }
constexpr int sequence_position(int step, int slot) { return kLeadingTokens + core::kNumSlots * step + slot; }

// Per-sample active sets -> [B, 5] float 0/1 (bit i of mask b -> column i).
at::Tensor mask_tensor(const std::vector<core::ImuMask>& masks);

// imu [B, T, 5, 12] float (T a multiple of 4) and the active locations, either [B, 5] (per window) or
// [B, T, 5] (per frame, for sensors that drop out mid-window), 0/1 -> tokens [B, T/4, 6, 36].
// An inactive location's values are zero whatever the raw input holds (acc 0, rotation matrix 0, so
// its 6D is 0 too: never identity); the root slot is always zero. Throws std::invalid_argument on shapes.
at::Tensor build_imu_tokens(const at::Tensor& imu, const at::Tensor& active);
at::Tensor build_imu_tokens(const at::Tensor& imu, const std::vector<core::ImuMask>& masks);

// IMUPoser's per-frame input (imu-synthesis.md §3): [B, T, 60] = acc / 30 of the 5 locations (15, location-
// major) then their R_world_sensor row-major (45); inactive locations all zero. Same `active` forms as above.
constexpr int kBaselineInputDim = 60;
at::Tensor build_baseline_inputs(const at::Tensor& imu, const at::Tensor& active);

// Left/right mirroring, the dataset builder's mirror_motion (conventions.md "Training data and augmentation")
// carried through to the sensors, so that a model trained on mirrored clips can also be asked about the mirror
// of what it measures. The world is reflected in its YZ plane, M = diag(-1, 1, 1): Y stays up and a window's
// first-frame facing stays +Z. Each wrist and pocket sensor takes its partner's place (the head stays), with
// acc -> M acc and R_world_sensor -> M R M: exactly the IMUs synthesised from the mirrored motion (the sensor
// sites are mirror images of each other, sites.cpp); with the noise model, a draw from the same distribution.
//   imu [.., 5, 12] (raw dataset layout) -> the same shape.
at::Tensor mirror_imu(const at::Tensor& imu);
//   active [.., 5] -> each location's partner's flag.
at::Tensor mirror_active(const at::Tensor& active);
//   joints [.., 22, 3] -> x negated, each joint with its partner (core::kSmplMirror): features::mirror_joints.
at::Tensor mirror_joint_positions(const at::Tensor& joints);
// Both models predict joints on HumanML3D's target skeleton (features::target_offsets_m), whose left and right
// bones differ by up to 9 mm, so a prediction mirrored back carries each bone with its partner's length. This
// scales each bone (child joint j from its parent, down the chain from the pelvis, directions kept) by
// |target bone j| / |target bone partner(j)|: joints on the target skeleton, mirrored, come back to it exactly.
//   joints [.., 22, 3] (after mirror_joint_positions) -> the same shape.
at::Tensor restore_mirrored_bone_lengths(const at::Tensor& joints);

}  // namespace ego4o::capture
