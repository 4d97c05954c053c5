// Pose accuracy metrics: MPJPE, PA-MPJPE (Umeyama), global error, jitter and root drift.
#include "pipeline/core/metrics.h"

#include <Eigen/Geometry>
#include <stdexcept>

namespace ego4o::core {

namespace {

void check_same_shape(const JointSeq& a, const JointSeq& b) {
  if (a.frames != b.frames || a.joints != b.joints) {
    throw std::invalid_argument("metrics: prediction and ground truth differ in shape");
  }
}

std::vector<Vec3> frame_of(const JointSeq& s, int t) {
  return {s.p_m.begin() + static_cast<long>(t) * s.joints, s.p_m.begin() + static_cast<long>(t + 1) * s.joints};
}

double frame_root_relative_error(const JointSeq& pred, const JointSeq& gt, int t) {
  double sum = 0;
  const Vec3 rp = pred.at(t, 0), rg = gt.at(t, 0);
  for (int j = 0; j < pred.joints; ++j) sum += ((pred.at(t, j) - rp) - (gt.at(t, j) - rg)).norm();
  return sum / pred.joints;
}

double frame_pa_error(const JointSeq& pred, const JointSeq& gt, int t) {
  const auto p = frame_of(pred, t), g = frame_of(gt, t);
  const auto aligned = procrustes_align(p, g);
  double sum = 0;
  for (size_t j = 0; j < g.size(); ++j) sum += (aligned[j] - g[j]).norm();
  return sum / static_cast<double>(g.size());
}

// Sum over t, j of |third difference| * fps^3, and the number of terms.
std::pair<double, long> jerk_sum(const JointSeq& s, double fps) {
  double sum = 0;
  long n = 0;
  const double f3 = fps * fps * fps;
  for (int t = 0; t + 3 < s.frames; ++t) {
    for (int j = 0; j < s.joints; ++j) {
      const Vec3 d3 = s.at(t + 3, j) - 3.0 * s.at(t + 2, j) + 3.0 * s.at(t + 1, j) - s.at(t, j);
      sum += d3.norm() * f3;
      ++n;
    }
  }
  return {sum, n};
}

}  // namespace

std::vector<Vec3> procrustes_align(const std::vector<Vec3>& src, const std::vector<Vec3>& dst) {
  if (src.size() != dst.size() || src.empty()) throw std::invalid_argument("procrustes_align: bad sizes");
  Eigen::Matrix3Xd S(3, src.size()), D(3, dst.size());
  for (size_t i = 0; i < src.size(); ++i) {
    S.col(static_cast<long>(i)) = src[i];
    D.col(static_cast<long>(i)) = dst[i];
  }
  const Eigen::Matrix4d T = Eigen::umeyama(S, D, true);
  std::vector<Vec3> out(src.size());
  for (size_t i = 0; i < src.size(); ++i) out[i] = T.topLeftCorner<3, 3>() * src[i] + T.topRightCorner<3, 1>();
  return out;
}

void PoseMetrics::add(const JointSeq& pred, const JointSeq& gt, double fps) {
  check_same_shape(pred, gt);
  if (!(fps > 0)) throw std::invalid_argument("metrics: fps must be > 0");
  for (int t = 0; t < pred.frames; ++t) {
    sum_mpjpe_ += frame_root_relative_error(pred, gt, t);
    sum_pa_ += frame_pa_error(pred, gt, t);
    double g = 0;
    for (int j = 0; j < pred.joints; ++j) g += (pred.at(t, j) - gt.at(t, j)).norm();
    sum_global_ += g / pred.joints;
  }
  frames_ += pred.frames;
  const auto [jp, np] = jerk_sum(pred, fps);
  const auto [jg, ng] = jerk_sum(gt, fps);
  sum_jitter_ += jp;
  sum_gt_jitter_ += jg;
  jerk_terms_ += np;
  (void)ng;
  if (pred.frames >= 2) {
    const int last = pred.frames - 1;
    const Vec3 dp = pred.at(last, 0) - pred.at(0, 0), dg = gt.at(last, 0) - gt.at(0, 0);
    sum_drift_m_ += (dp - dg).norm();
    seconds_ += last / fps;
  }
}

void PoseMetrics::merge(const PoseMetrics& o) {
  frames_ += o.frames_;
  sum_mpjpe_ += o.sum_mpjpe_;
  sum_pa_ += o.sum_pa_;
  sum_global_ += o.sum_global_;
  jerk_terms_ += o.jerk_terms_;
  sum_jitter_ += o.sum_jitter_;
  sum_gt_jitter_ += o.sum_gt_jitter_;
  sum_drift_m_ += o.sum_drift_m_;
  seconds_ += o.seconds_;
}

double mpjpe_m(const JointSeq& pred, const JointSeq& gt) {
  check_same_shape(pred, gt);
  double s = 0;
  for (int t = 0; t < pred.frames; ++t) s += frame_root_relative_error(pred, gt, t);
  return pred.frames ? s / pred.frames : 0.0;
}

double pa_mpjpe_m(const JointSeq& pred, const JointSeq& gt) {
  check_same_shape(pred, gt);
  double s = 0;
  for (int t = 0; t < pred.frames; ++t) s += frame_pa_error(pred, gt, t);
  return pred.frames ? s / pred.frames : 0.0;
}

double jitter_m_s3(const JointSeq& seq, double fps) {
  const auto [s, n] = jerk_sum(seq, fps);
  return n ? s / static_cast<double>(n) : 0.0;
}

}  // namespace ego4o::core
