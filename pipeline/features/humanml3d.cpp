// HumanML3D motion_representation (process_file, recover_*) in float64, quirks kept (humanml3d.md §3-§8).
#include "pipeline/features/humanml3d.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "pipeline/core/skeleton.h"

namespace ego4o::features {

using core::JointSeq;
using core::Mat3;
using core::Quat;
using core::Vec3;

const std::array<Vec3, kJoints>& raw_offsets() {
  // paramUtil.t2m_raw_offsets (humanml3d.md §2).
  static const std::array<Vec3, kJoints> raw = {
      Vec3(0, 0, 0),  Vec3(1, 0, 0),  Vec3(-1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(0, -1, 0),
      Vec3(0, 1, 0),  Vec3(0, -1, 0), Vec3(0, -1, 0), Vec3(0, 1, 0), Vec3(0, 0, 1),  Vec3(0, 0, 1),
      Vec3(0, 1, 0),  Vec3(1, 0, 0),  Vec3(-1, 0, 0), Vec3(0, 0, 1), Vec3(0, -1, 0), Vec3(0, -1, 0),
      Vec3(0, -1, 0), Vec3(0, -1, 0), Vec3(0, -1, 0), Vec3(0, -1, 0)};
  return raw;
}

const std::array<Vec3, kJoints>& target_skeleton_joints_m() {
  // Rows 0..21 of ../shared/data/humanml3d-sample/tmr/skeleton_example_h3d.npy ((52,3) float64, TMR's copy of
  // frame 0 of HumanML3D subject 000021 = t2m_tgt_skel_id), printed with repr(); the golden README says the
  // reference run used exactly this array. tests/test_features_golden.cpp checks these against the file.
  static const std::array<Vec3, kJoints> joints = {
      Vec3(-0.032778795808553696, 0.9845883250236511, 0.8220340013504028),
      Vec3(-0.05078006535768509, 0.899807870388031, 0.7662444710731506),
      Vec3(-0.029623907059431076, 0.8932549357414246, 0.8830472230911255),
      Vec3(-0.0827392190694809, 1.1062910556793213, 0.823647677898407),
      Vec3(-0.04644011706113815, 0.5086480975151062, 0.7224903702735901),
      Vec3(-0.05053192377090454, 0.5060234069824219, 0.9261917471885681),
      Vec3(-0.056224189698696136, 1.2467718124389648, 0.8155515193939209),
      Vec3(-0.12119458615779877, 0.08446693420410156, 0.7609673738479614),
      Vec3(-0.10520601272583008, 0.08556050062179565, 0.8888561725616455),
      Vec3(-0.05220288038253784, 1.3039767742156982, 0.8170124292373657),
      Vec3(-0.00019541755318641663, 0.028704404830932617, 0.7079759836196899),
      Vec3(0.029135722666978836, 0.027199983596801758, 0.9183927178382874),
      Vec3(-0.06975682079792023, 1.522566318511963, 0.8224256634712219),
      Vec3(-0.07016853988170624, 1.4177966117858887, 0.742013156414032),
      Vec3(-0.058984074741601944, 1.4234843254089355, 0.8959465622901917),
      Vec3(-0.0015960969030857086, 1.5913610458374023, 0.7872335910797119),
      Vec3(-0.10370944440364838, 1.4016003608703613, 0.615779459476471),
      Vec3(-0.055603042244911194, 1.4214637279510498, 1.01886785030365),
      Vec3(-0.13465546071529388, 1.1467429399490356, 0.608241081237793),
      Vec3(-0.09778346121311188, 1.1646476984024048, 1.0573854446411133),
      Vec3(-0.05406394973397255, 0.8948581218719482, 0.5795830488204956),
      Vec3(-0.009182747453451157, 0.9147475957870483, 1.1077156066894531),
  };
  return joints;
}

const std::array<Vec3, kJoints>& target_offsets_m() {
  static const std::array<Vec3, kJoints> offsets = [] {
    std::array<Vec3, kJoints> o{};
    const auto& J = target_skeleton_joints_m();
    o[0] = Vec3::Zero();
    for (int j = 1; j < kJoints; ++j) {
      // Skeleton.get_offsets_joints stores the length in a float32 tensor.
      const double len = static_cast<float>((J[j] - J[core::kSmplParents[j]]).norm());
      o[j] = raw_offsets()[j] * len;
    }
    return o;
  }();
  return offsets;
}

namespace {

// scipy.ndimage.gaussian_filter1d(sigma=20, truncate=4.0): radius int(4*20+0.5) = 80, 161 taps.
constexpr int kSmoothRadius = 80;
constexpr double kSmoothSigma = 20.0;

const std::array<double, 2 * kSmoothRadius + 1>& gaussian_weights() {
  static const auto w = [] {
    std::array<double, 2 * kSmoothRadius + 1> k{};
    double sum = 0;
    for (int i = -kSmoothRadius; i <= kSmoothRadius; ++i) {
      k[i + kSmoothRadius] = std::exp(-0.5 * i * i / (kSmoothSigma * kSmoothSigma));
      sum += k[i + kSmoothRadius];
    }
    for (auto& x : k) x /= sum;
    return k;
  }();
  return w;
}

// Mode 'nearest': samples beyond either end repeat the edge value.
std::vector<double> gaussian_smooth_nearest(const std::vector<double>& x) {
  const auto& w = gaussian_weights();
  const int n = static_cast<int>(x.size());
  std::vector<double> y(n, 0.0);
  for (int t = 0; t < n; ++t) {
    double s = 0;
    for (int k = -kSmoothRadius; k <= kSmoothRadius; ++k) s += w[k + kSmoothRadius] * x[std::clamp(t + k, 0, n - 1)];
    y[t] = s;
  }
  return y;
}

// v / |v|; a zero-length bone (coincident joints, NaN in the reference) falls back to `fallback`.
Vec3 unit_or(const Vec3& v, const Vec3& fallback) {
  const double n = v.norm();
  return n > 1e-12 ? Vec3(v / n) : fallback;
}

void check_joints(const JointSeq& joints, int min_frames, const char* who) {
  if (joints.joints < kJoints || joints.frames < min_frames)
    throw std::invalid_argument(std::string(who) + ": need >= " + std::to_string(min_frames) +
                                " frames of >= 22 joints, got " + std::to_string(joints.frames) + " x " +
                                std::to_string(joints.joints));
}

JointSeq first_22(const JointSeq& joints) {
  if (joints.joints == kJoints) return joints;
  JointSeq out(joints.frames, kJoints);
  for (int t = 0; t < joints.frames; ++t)
    for (int j = 0; j < kJoints; ++j) out.at(t, j) = joints.at(t, j);
  return out;
}

// Heading quaternion of recover_root_rot_pos: r[t] = (cos a, 0, sin a, 0), a = sum of the half-angle rates.
struct RootPath {
  std::vector<Quat> r;    // world -> heading
  std::vector<Vec3> p_m;  // root position
};

RootPath recover_root(const FeatureSeq& f) {
  RootPath out;
  out.r.resize(f.rows);
  out.p_m.resize(f.rows);
  double a = 0;
  Vec3 p = Vec3::Zero();
  for (int t = 0; t < f.rows; ++t) {
    if (t > 0) a += f.at(t - 1, kRootRotVel);
    out.r[t] = Quat(std::cos(a), 0, std::sin(a), 0);
    if (t > 0) p += out.r[t].conjugate() * Vec3(f.at(t - 1, kRootLinVel), 0, f.at(t - 1, kRootLinVel + 1));
    out.p_m[t] = Vec3(p.x(), f.at(t, kRootY), p.z());
  }
  return out;
}

}  // namespace

JointSeq uniform_skeleton(const JointSeq& joints, double* scale_out) {
  check_joints(joints, 1, "uniform_skeleton");
  const auto& tgt = target_offsets_m();
  // Leg length = |R_knee offset| + |R_ankle offset| of frame 0 (l_idx1, l_idx2 = 5, 8); the reference takes the
  // max-abs component of an axis-aligned offset, i.e. the bone length.
  const double src_leg = (joints.at(0, 5) - joints.at(0, 2)).norm() + (joints.at(0, 8) - joints.at(0, 5)).norm();
  const double tgt_leg = tgt[5].norm() + tgt[8].norm();
  const double scale = tgt_leg / src_leg;
  if (scale_out) *scale_out = scale;
  // IK then FK with the target offsets: every bone's global rotation is the swing from its raw direction onto
  // the source bone, so FK places child = parent + target length x source bone direction (§3.1).
  JointSeq out(joints.frames, kJoints);
  for (int t = 0; t < joints.frames; ++t) {
    out.at(t, 0) = joints.at(t, 0) * scale;
    for (const auto& chain : kChains) {
      for (size_t i = 1; i < chain.size() && chain[i] >= 0; ++i) {
        const int a = chain[i - 1], b = chain[i];
        const Vec3 dir = unit_or(joints.at(t, b) - joints.at(t, a), raw_offsets()[b]);
        out.at(t, b) = out.at(t, a) + dir * tgt[b].norm();
      }
    }
  }
  return out;
}

Canonical canonicalize(const JointSeq& joints, bool use_uniform_skeleton) {
  check_joints(joints, 1, "canonicalize");
  Canonical c;
  double scale = 1.0;
  c.joints = use_uniform_skeleton ? uniform_skeleton(joints, &scale) : first_22(joints);
  JointSeq& P = c.joints;

  // Floor: min y over all frames and joints.
  double floor_y = std::numeric_limits<double>::infinity();
  for (const auto& p : P.p_m) floor_y = std::min(floor_y, p.y());
  // XZ origin: frame 0's root.
  const Vec3 offset(P.at(0, 0).x(), floor_y, P.at(0, 0).z());
  for (auto& p : P.p_m) p -= offset;

  // Face +Z with the correct joint order: across = (R_hip - L_hip) + (R_shoulder - L_shoulder) (§3.4).
  const Vec3 across = ((P.at(0, 2) - P.at(0, 1)) + (P.at(0, 17) - P.at(0, 16))).normalized();
  const Vec3 forward = Vec3::UnitY().cross(across).normalized();
  const Quat q0 = core::quat_between(forward, Vec3::UnitZ());
  const Mat3 R0 = q0.toRotationMatrix();
  for (auto& p : P.p_m) p = R0 * p;

  c.transform.scale = scale;
  c.transform.offset_m = offset;
  c.transform.q_canon_world = q0;
  return c;
}

FeatureSeq features_from_canonical_joints(const JointSeq& joints_in, double contact_threshold_m2) {
  check_joints(joints_in, 2, "features_from_canonical_joints");
  const JointSeq& P = joints_in;  // only joints 0..21 are read
  const int T = P.frames;
  const auto& raw = raw_offsets();

  // IK facing with the reference's hip swap: [2,1,17,16] unpacked as (l_hip, r_hip, sdr_r, sdr_l), so
  // across = (p1 - p2) + (p17 - p16); forward = y x across, Gaussian-smoothed over time in float64, then
  // normalised (humanml3d.md §3 IK, quirk 1).
  std::vector<double> fx(T), fz(T);
  for (int t = 0; t < T; ++t) {
    const Vec3 across = ((P.at(t, 1) - P.at(t, 2)) + (P.at(t, 17) - P.at(t, 16))).normalized();
    // (0,1,0) x (ax, ay, az) = (az, 0, -ax); not normalised before the filter, like the reference.
    fx[t] = across.z();
    fz[t] = -across.x();
  }
  fx = gaussian_smooth_nearest(fx);
  fz = gaussian_smooth_nearest(fz);
  std::vector<Quat> r(T);  // root_quat: world -> heading
  for (int t = 0; t < T; ++t) r[t] = core::quat_between(Vec3(fx[t], 0, fz[t]).normalized(), Vec3::UnitZ());
  r[0] = Quat::Identity();  // quirk: root_quat[0] is overwritten with identity

  FeatureSeq F(T - 1);
  std::vector<Quat> local(kJoints);
  for (int t = 0; t < T; ++t) {
    const bool has_row = t < T - 1;  // row t uses frames t and t+1; the last frame only feeds velocities
    // Local rotations: per chain R starts at the heading (also for the arm chains at joint 9, issue #119);
    // each bone's global rotation is the swing from its raw direction to the bone.
    for (const auto& chain : kChains) {
      Quat R = r[t];
      for (size_t i = 1; i < chain.size() && chain[i] >= 0; ++i) {
        const int a = chain[i - 1], b = chain[i];
        const Vec3 v = unit_or(P.at(t, b) - P.at(t, a), raw[b]);
        const Quat g = core::quat_between(raw[b], v);
        local[b] = R.conjugate() * g;
        R = R * local[b];
      }
    }
    if (!has_row) break;
    float* row = F.row(t);
    const Quat& rt = r[t];
    const Quat& rn = r[t + 1];
    const Vec3 root = P.at(t, 0), root_next = P.at(t + 1, 0);

    // Root: half-angle yaw rate arcsin((r[t+1] r[t]^-1).y), velocity in the heading of frame t+1, height.
    const Quat dq = rn * rt.conjugate();
    row[kRootRotVel] = static_cast<float>(std::asin(std::clamp(dq.y(), -1.0, 1.0)));
    const Vec3 v_root = rn * (root_next - root);
    row[kRootLinVel] = static_cast<float>(v_root.x());
    row[kRootLinVel + 1] = static_cast<float>(v_root.z());
    row[kRootY] = static_cast<float>(root.y());

    const Mat3 Rt = rt.toRotationMatrix();
    const Vec3 root_xz(root.x(), 0, root.z());
    for (int j = 1; j < kJoints; ++j) {
      const Vec3 ric = Rt * (P.at(t, j) - root_xz);
      for (int k = 0; k < 3; ++k) row[ric_index(j) + k] = static_cast<float>(ric[k]);
      const auto sixd = core::to_6d_columns(local[j].normalized().toRotationMatrix());
      for (int k = 0; k < 6; ++k) row[rot_index(j) + k] = static_cast<float>(sixd[k]);
    }
    for (int j = 0; j < kJoints; ++j) {
      const Vec3 vel = Rt * (P.at(t + 1, j) - P.at(t, j));  // heading of frame t (quirk 4)
      for (int k = 0; k < 3; ++k) row[vel_index(j) + k] = static_cast<float>(vel[k]);
    }
    for (int c = 0; c < 4; ++c) {
      const int j = kContactJoints[c];
      row[kContactBegin + c] = (P.at(t + 1, j) - P.at(t, j)).squaredNorm() < contact_threshold_m2 ? 1.f : 0.f;
    }
  }
  return F;
}

JointSeq recover_from_ric(const FeatureSeq& f) {
  const RootPath root = recover_root(f);
  JointSeq out(f.rows, kJoints);
  for (int t = 0; t < f.rows; ++t) {
    const Mat3 R_world_heading = root.r[t].conjugate().toRotationMatrix();
    out.at(t, 0) = root.p_m[t];
    const float* row = f.row(t);
    for (int j = 1; j < kJoints; ++j) {
      const int i = ric_index(j);
      Vec3 p = R_world_heading * Vec3(row[i], row[i + 1], row[i + 2]);
      p.x() += root.p_m[t].x();
      p.z() += root.p_m[t].z();
      out.at(t, j) = p;
    }
  }
  return out;
}

JointSeq recover_from_rot(const FeatureSeq& f) {
  const RootPath root = recover_root(f);
  const auto& off = target_offsets_m();
  JointSeq out(f.rows, kJoints);
  std::array<Mat3, kJoints> local;
  for (int t = 0; t < f.rows; ++t) {
    const float* row = f.row(t);
    for (int j = 1; j < kJoints; ++j) {
      core::Sixd d;
      for (int k = 0; k < 6; ++k) d[k] = row[rot_index(j) + k];
      local[j] = core::from_6d_columns(d);
    }
    const Mat3 R_root = root.r[t].toRotationMatrix();
    out.at(t, 0) = root.p_m[t];
    for (const auto& chain : kChains) {
      Mat3 R = R_root;
      for (size_t i = 1; i < chain.size() && chain[i] >= 0; ++i) {
        const int a = chain[i - 1], b = chain[i];
        R = R * local[b];
        out.at(t, b) = R * off[b] + out.at(t, a);
      }
    }
  }
  return out;
}

Extraction FeatureExtractor::extract(const JointSeq& joints) const {
  check_joints(joints, 2, "FeatureExtractor::extract");
  Extraction e;
  e.canonical = canonicalize(joints, params_.uniform_skeleton);
  e.features = features_from_canonical_joints(e.canonical.joints, params_.contact_threshold_m2);
  return e;
}

}  // namespace ego4o::features
