// The models' per-frame IMU input (conventions.md "Tokens" and "IMUs"): one definition for the offline model
// inputs (capture), the live tokenizer (stream), the daemon's estimator and the refinement, which must agree
// (to float rounding: the tokenizer multiplies by 1/30 in double, the model inputs divide floats by 30).
#pragma once

namespace ego4o::core {

// Every model sees the world-frame free acceleration divided by this (IMUPoser and the Ego4o code).
constexpr double kModelAccScale = 30.0;

// Per 4-frame step and slot, 4 frames x (acc / 30 (3) + the first two ROWS of R_world_sensor (6)) = 36 values,
// frame-major: [f0 ax ay az r0..r5, f1 ..., f2 ..., f3 ...].
constexpr int kFramesPerToken = 4;
constexpr int kValuesPerFrame = 9;
constexpr int kTokenValues = kFramesPerToken * kValuesPerFrame;  // 36

}  // namespace ego4o::core
