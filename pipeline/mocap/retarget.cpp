// Retargeting to SMPL-22: joint maps applied, rotations corrected to the SMPL T-pose convention, floor, resampling.
#include "pipeline/mocap/retarget.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pipeline/core/skeleton.h"
#include "pipeline/mocap/joint_maps.h"

namespace ego4o::mocap {

using core::kBodyJoints;
using core::Mat3;
using core::Quat;
using core::Vec3;

namespace {

int resolve(const SourceMotion& s, std::string_view name) { return name == "#root" ? 0 : s.find_joint(name); }

bool fits(const SourceMotion& s, const maps::JointMap& m) {
  for (const auto& j : m.joints) {
    if (resolve(s, j.a) < 0) return false;
    // The interpolated point needs b to be a child of a (retarget() relies on it): a file that moved a bone
    // elsewhere is a skeleton this map does not fit, not a programming error.
    if (!j.b.empty() && (resolve(s, j.b) < 0 || s.parents[resolve(s, j.b)] != resolve(s, j.a))) return false;
    if (!j.driver.empty() && resolve(s, j.driver) < 0) return false;
    if (!j.twist_from.empty() && resolve(s, j.twist_from) < 0) return false;
  }
  return !m.accepts || m.accepts(s);
}

const maps::JointMap* choose(const SourceMotion& s) {
  for (const auto& m : maps::all()) {
    if (fits(s, m)) return &m;
  }
  return nullptr;
}

Vec3 smpl_rest_dir(int child) { return core::kSmplRestOffsets[child].normalized(); }

// An orthonormal frame (columns) whose first axis is x and whose second lies in the plane of x and y.
Mat3 frame_of(const Vec3& x, const Vec3& y) {
  Mat3 F;
  const Vec3 e1 = x.normalized();
  const Vec3 e3 = e1.cross(y).normalized();
  F.col(0) = e1;
  F.col(1) = e3.cross(e1);
  F.col(2) = e3;
  return F;
}

// The frame (from `first` on) that looks most like standing at ease: the smallest summed angle of thighs, shins,
// upper arms and forearms from straight down and of the spine and neck from straight up.
template <class Point>
int neutral_frame(const SourceMotion& src, const Mat3& A, int first, Point point) {
  using namespace core;
  static constexpr int kDown[] = {kLKnee, kRKnee, kLAnkle, kRAnkle, kLElbow, kRElbow, kLWrist, kRWrist};
  static constexpr int kUp[] = {kSpine2, kSpine3, kNeck, kHead};
  int best = first;
  double best_score = 1e300;
  for (int t = first; t < src.frames(); ++t) {
    const Vec3* p = &src.p_world_m.at(t, 0);
    auto dir = [&](int c) { return Vec3(A * (point(p, c) - point(p, kSmplParents[c]))).normalized(); };
    double score = 0;
    for (int c : kDown) score += std::acos(std::clamp(-dir(c).y(), -1.0, 1.0));
    for (int c : kUp) score += std::acos(std::clamp(dir(c).y(), -1.0, 1.0));
    if (score < best_score) {
      best_score = score;
      best = t;
    }
  }
  return best;
}

}  // namespace

std::string find_joint_map(const SourceMotion& src) {
  const auto* m = choose(src);
  return m ? std::string(m->name) : std::string();
}

core::SmplMotion retarget(const SourceMotion& src, RetargetInfo* info) {
  const maps::JointMap* map = choose(src);
  if (!map) {
    std::string names;
    for (size_t j = 0; j < src.joint_names.size() && j < 12; ++j) names += (j ? ", " : "") + src.joint_names[j];
    throw std::runtime_error(src.file + ": no SMPL joint map fits this skeleton (joints: " + names + ", ...)");
  }
  const int J = src.joints();
  if (src.frames() < 1) throw std::runtime_error(src.file + ": no frames to retarget");

  // Resolve the map to source indices; each interpolated point must be rigid in its joint's frame.
  std::array<int, kBodyJoints> ia{}, ib{}, id{}, itw{};
  std::array<double, kBodyJoints> f{};
  for (int k = 0; k < kBodyJoints; ++k) {
    const auto& s = map->joints[k];
    ia[k] = resolve(src, s.a);
    ib[k] = s.b.empty() ? -1 : resolve(src, s.b);
    id[k] = s.driver.empty() ? ia[k] : resolve(src, s.driver);
    itw[k] = s.twist_from.empty() ? -1 : resolve(src, s.twist_from);
    f[k] = s.f;
    if (ib[k] >= 0 && src.parents[ib[k]] != ia[k]) {
      throw std::logic_error("joint map " + std::string(map->name) + ": " + std::string(s.b) + " is not a child of " +
                             std::string(s.a));
    }
  }
  const Mat3 A = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(map->A.data());

  std::array<int, kBodyJoints> child{};  // first SMPL child (pelvis: left hip, spine3: neck)
  child.fill(-1);
  for (int c = 1; c < kBodyJoints; ++c) {
    const int p = core::kSmplParents[c];
    if (child[p] < 0) child[p] = c;
  }
  const int first = src.frames() > map->leading_frames ? map->leading_frames : 0;
  const int T = src.frames() - first;

  auto point = [&](const Vec3* p, int k) -> Vec3 {
    const Vec3& pa = p[ia[k]];
    return ib[k] < 0 ? pa : Vec3(pa + f[k] * (p[ib[k]] - pa));
  };

  // Reference pose: mapped positions and driver rotations (our axes).
  std::vector<Vec3> ref_src(J);
  std::vector<Mat3> ref_R(J, Mat3::Identity());
  int ref_frame = -1;
  if (map->reference == maps::Reference::kRest) {
    for (int j = 0; j < J; ++j)
      ref_src[j] = (src.parents[j] < 0 ? Vec3::Zero() : ref_src[src.parents[j]]) + src.rest_offset_m[j];
  } else {
    const int t_ref = neutral_frame(src, A, first, [&](const Vec3* p, int k) { return point(p, k); });
    for (int j = 0; j < J; ++j) {
      ref_src[j] = src.p_world_m.at(t_ref, j);
      ref_R[j] = src.rot(t_ref, j);
    }
    ref_frame = t_ref - first;
  }
  // The bone axis (driver frame) about which twist_from's twist is taken: rigid, so read off the reference.
  std::array<Vec3, kBodyJoints> twist_axis;
  for (int k = 0; k < kBodyJoints; ++k) {
    if (itw[k] < 0) continue;
    if (child[k] < 0) throw std::logic_error("joint map " + std::string(map->name) + ": twist on a leaf");
    twist_axis[k] =
        (ref_R[id[k]].transpose() * (point(ref_src.data(), child[k]) - point(ref_src.data(), k))).normalized();
  }
  // The source rotation an SMPL joint follows (source axes): its driver's, with twist_from's twist about the bone.
  auto driver_rot = [&](const Mat3* R, int k) -> Mat3 {
    const Mat3& Gd = R[id[k]];
    if (itw[k] < 0) return Gd;
    const Quat q = core::matrix_to_quat(Gd.transpose() * R[itw[k]]);
    const Vec3& n = twist_axis[k];
    Quat tw(q.w(), 0, 0, 0);
    tw.vec() = q.vec().dot(n) * n;
    if (tw.norm() < 1e-9) return Gd;  // a half-turn swing: the twist is undefined, take none
    return Gd * core::quat_to_matrix(tw.normalized());
  };
  std::array<Vec3, kBodyJoints> P_ref;
  std::array<Mat3, kBodyJoints> G_ref;
  for (int k = 0; k < kBodyJoints; ++k) {
    P_ref[k] = A * point(ref_src.data(), k);
    G_ref[k] = A * driver_rot(ref_R.data(), k) * A.transpose();
  }

  // B_k: the SMPL bone rotation the reference pose has (docs/DATA.md "Rotations"). The reference is a
  // standing pose, so it is compared with the SMPL T-pose turned to the subject's heading H (from the hips):
  // a joint with one child gets the smallest swing, in that heading frame, that turns the SMPL rest direction
  // of its bone onto the reference one; pelvis and spine3 the smallest swing of their left-right axis (hips,
  // collars): a pitch of the spine between skeletons is a matter of where each places its joints, not a pose;
  // the head is upright in the reference (H); wrists and feet follow their parent (a hand hanging with its arm
  // in an I-pose rest is not a bent wrist). Swings are taken per bone, never chained, so a parent's correction
  // does not become a twist of its child (a 25 degree spine pitch would twist an arm held along X).
  const Vec3 lat_ref = P_ref[core::kLHip] - P_ref[core::kRHip];
  const Vec3 lat_smpl = core::kSmplRestOffsets[core::kLHip] - core::kSmplRestOffsets[core::kRHip];
  // Yaw about +Y taking the SMPL hip axis onto the reference one (angle of a horizontal vector: atan2(-z, x)).
  const Mat3 H = core::rot_y(std::atan2(-lat_ref.z(), lat_ref.x()) - std::atan2(-lat_smpl.z(), lat_smpl.x()));
  auto swing = [&](const Vec3& smpl_dir, const Vec3& ref_dir) {
    return Mat3(
        H * core::quat_to_matrix(core::quat_between(smpl_dir.normalized(), (H.transpose() * ref_dir).normalized())));
  };
  std::array<Mat3, kBodyJoints> B;
  for (int k = 0; k < kBodyJoints; ++k) {
    if (k == core::kPelvis) {
      B[k] = swing(core::kSmplRestOffsets[core::kLHip] - core::kSmplRestOffsets[core::kRHip], lat_ref);
    } else if (k == core::kSpine3) {
      B[k] = swing(core::kSmplRestOffsets[core::kLCollar] - core::kSmplRestOffsets[core::kRCollar],
                   P_ref[core::kLCollar] - P_ref[core::kRCollar]);
    } else if (k == core::kHead) {
      B[k] = H;
    } else if (child[k] < 0) {
      B[k] = B[core::kSmplParents[k]];
    } else {
      B[k] = swing(core::kSmplRestOffsets[child[k]], P_ref[child[k]] - P_ref[k]);
    }
  }
  // Rigs that state their anatomical axes (rig_axis): the twist of the reference comes from the rig, not from
  // the smallest swing, so every clip of the rig gets the same Q whatever its arms do in its neutral frame.
  std::array<Vec3, kBodyJoints> hinge_ref;
  for (int k = 0; k < kBodyJoints; ++k) {
    const char ax = map->joints[k].rig_axis;
    if (!ax) continue;
    // SMPL T-pose directions of that axis: knees flex about the lateral X; elbows, palms down, about the
    // vertical Y; head and pelvis face +Z.
    const bool leg = k == core::kLHip || k == core::kRHip || k == core::kLKnee || k == core::kRKnee;
    const bool trunk = k == core::kHead || k == core::kPelvis;  // a forward axis, not a hinge
    const Vec3 h_smpl = trunk ? Vec3::UnitZ() : leg ? Vec3::UnitX() : Vec3::UnitY();
    Vec3 h_ref = G_ref[k] * A * Vec3::Unit(ax - 'x');
    // The sign: a knee or elbow shares its hinge with its parent bone, whose sign was settled first; otherwise
    // the swing's guess, reliable for a thigh or upper arm in a neutral stand.
    const int p = core::kSmplParents[k];
    const bool shared = !trunk && p >= 0 && map->joints[p].rig_axis == ax;
    if (h_ref.dot(shared ? hinge_ref[p] : Vec3(B[k] * h_smpl)) < 0) h_ref = -h_ref;
    hinge_ref[k] = h_ref;
    if (trunk) {
      // Up is the rig axis nearest to the swing's up.
      Vec3 up_ref = Vec3::Zero();
      for (int i = 0; i < 3; ++i) {
        const Vec3 e = G_ref[k] * A * Vec3::Unit(i);
        if (std::abs(e.dot(B[k] * Vec3::UnitY())) > std::abs(up_ref.dot(B[k] * Vec3::UnitY()))) up_ref = e;
      }
      if (up_ref.dot(B[k] * Vec3::UnitY()) < 0) up_ref = -up_ref;
      B[k] = frame_of(up_ref, h_ref) * frame_of(Vec3::UnitY(), h_smpl).transpose();
    } else {
      B[k] =
          frame_of(P_ref[child[k]] - P_ref[k], h_ref) * frame_of(core::kSmplRestOffsets[child[k]], h_smpl).transpose();
    }
  }
  std::array<Mat3, kBodyJoints> Q;
  for (int k = 0; k < kBodyJoints; ++k) Q[k] = G_ref[k].transpose() * B[k];

  core::SmplMotion out;
  out.fps = src.fps;
  out.source = src.file;
  out.joints = core::JointSeq(T, kBodyJoints);
  out.R_world_bone.resize(static_cast<size_t>(T) * kBodyJoints);
  const Mat3 At = A.transpose();
  for (int t = 0; t < T; ++t) {
    const Vec3* p = &src.p_world_m.at(t + first, 0);
    for (int k = 0; k < kBodyJoints; ++k) {
      out.joints.at(t, k) = A * point(p, k);
      out.rot(t, k) = A * driver_rot(&src.rot(t + first, 0), k) * At * Q[k];
    }
  }
  // Floor: the lowest ankle or foot joint over the clip goes to y = 0.
  double floor_y = 1e300;
  for (int t = 0; t < T; ++t) {
    for (int k : {core::kLAnkle, core::kRAnkle, core::kLFoot, core::kRFoot})
      floor_y = std::min(floor_y, out.joints.at(t, k).y());
  }
  for (auto& p : out.joints.p_m) p.y() -= floor_y;

  if (info) {
    info->joint_map = std::string(map->name);
    info->reference = map->reference == maps::Reference::kRest ? "rest" : "frame " + std::to_string(ref_frame);
    info->dropped_frames = first;
    info->floor_y_m = floor_y;
  }
  return out;
}

core::SmplMotion resample(const core::SmplMotion& m, double fps) {
  if (!(fps > 0) || !(m.fps > 0)) throw std::invalid_argument("resample: frame rates must be > 0");
  if (std::abs(fps - m.fps) < 1e-9 * m.fps || m.frames() <= 1) {
    core::SmplMotion same = m;
    same.fps = m.frames() <= 1 ? fps : m.fps;
    return same;
  }
  const int N = m.frames();
  const int J = m.joints.joints;
  const double duration_s = (N - 1) / m.fps;
  const int M = static_cast<int>(std::floor(duration_s * fps + 1e-9)) + 1;
  core::SmplMotion out;
  out.fps = fps;
  out.source = m.source;
  out.joints = core::JointSeq(M, J);
  out.R_world_bone.resize(static_cast<size_t>(M) * J);
  for (int k = 0; k < M; ++k) {
    const double x = k * m.fps / fps;  // position in source frames
    int i = static_cast<int>(std::floor(x));
    i = std::clamp(i, 0, N - 2);
    const double a = std::clamp(x - i, 0.0, 1.0);
    for (int j = 0; j < J; ++j) {
      out.joints.at(k, j) = (1.0 - a) * m.joints.at(i, j) + a * m.joints.at(i + 1, j);
      if (!m.R_world_bone.empty()) {
        const Quat q = core::slerp(core::matrix_to_quat(m.rot(i, j)), core::matrix_to_quat(m.rot(i + 1, j)), a);
        out.rot(k, j) = core::quat_to_matrix(q);
      }
    }
  }
  if (m.R_world_bone.empty()) out.R_world_bone.clear();
  return out;
}

AxisError bone_axis_error(const core::SmplMotion& m, int child) {
  AxisError e;
  const int p = core::kSmplParents[child];
  if (p < 0 || m.frames() == 0) return e;
  const Vec3 rest = smpl_rest_dir(child);
  double sum = 0;
  for (int t = 0; t < m.frames(); ++t) {
    const Vec3 d = (m.joints.at(t, child) - m.joints.at(t, p)).normalized();
    const Vec3 r = m.rot(t, p) * rest;
    const double ang = std::atan2(r.cross(d).norm(), r.dot(d)) * 180.0 / M_PI;
    sum += ang;
    e.max_deg = std::max(e.max_deg, ang);
  }
  e.mean_deg = sum / m.frames();
  return e;
}

}  // namespace ego4o::mocap
