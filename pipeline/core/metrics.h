// Pose accuracy metrics as the Ego4o evaluation defines them (conventions.md "Metrics"), bug fixed.
#pragma once

#include "pipeline/core/motion.h"

namespace ego4o::core {

// Per-frame similarity transform (scale, rotation, translation) that best maps `src` onto `dst`
// in the least-squares sense (Umeyama 1991). Returns the aligned copy of `src`.
std::vector<Vec3> procrustes_align(const std::vector<Vec3>& src, const std::vector<Vec3>& dst);

// Sums over frames, so windows of any length pool exactly as "all frames pooled across windows".
class PoseMetrics {
 public:
  // Adds one window. pred and gt must have the same shape; `fps` is the real frame rate.
  void add(const JointSeq& pred, const JointSeq& gt, double fps);
  void merge(const PoseMetrics& other);

  // Root-relative: joint 0 subtracted per frame from both, mean L2 over all joints (the paper's MPJPE).
  double mpjpe_mm() const { return frames_ ? 1000.0 * sum_mpjpe_ / frames_ : 0.0; }
  // Similarity-Procrustes aligned per frame.
  double pa_mpjpe_mm() const { return frames_ ? 1000.0 * sum_pa_ / frames_ : 0.0; }
  // No alignment beyond the window's own: an evaluation window starts both at the origin facing +Z, so this is
  // the error a live user sees within one window (4.9 s at 148 frames), not a stream's accumulated drift.
  double global_mpjpe_mm() const { return frames_ ? 1000.0 * sum_global_ / frames_ : 0.0; }
  // Mean jerk magnitude of the global positions, km/s^3 (third difference times fps^3).
  double jitter_km_s3() const { return jerk_terms_ ? sum_jitter_ / jerk_terms_ / 1000.0 : 0.0; }
  double gt_jitter_km_s3() const { return jerk_terms_ ? sum_gt_jitter_ / jerk_terms_ / 1000.0 : 0.0; }
  // Root position drift: end-point error of the root displacement over a window, per second.
  double root_drift_m_per_s() const { return seconds_ > 0 ? sum_drift_m_ / seconds_ : 0.0; }
  long frames() const { return frames_; }

 private:
  long frames_ = 0;
  double sum_mpjpe_ = 0, sum_pa_ = 0, sum_global_ = 0;
  long jerk_terms_ = 0;
  double sum_jitter_ = 0, sum_gt_jitter_ = 0;
  double sum_drift_m_ = 0, seconds_ = 0;
};

// Single-window helpers (metres, not mm, for tests and inline checks).
double mpjpe_m(const JointSeq& pred, const JointSeq& gt);
double pa_mpjpe_m(const JointSeq& pred, const JointSeq& gt);
double jitter_m_s3(const JointSeq& seq, double fps);

}  // namespace ego4o::core
