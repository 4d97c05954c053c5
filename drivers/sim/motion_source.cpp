// The simulated wearer's motions: a procedural T-pose and walk made with SMPL forward kinematics, or mocap files.
#include "drivers/sim/motion_source.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pipeline/core/skeleton.h"
#include "pipeline/mocap/mocap.h"
#include "pipeline/mocap/retarget.h"

namespace ego4o::drivers::sim {

namespace {

using core::Mat3;
using core::rot_x;
using core::rot_y;
using core::rot_z;
using core::Vec3;

constexpr std::string_view kBuiltinPrefix = "builtin:";

// The gait (a plausible adult walk, not a measured one): cycle 1.1 s (~1.8 steps/s), 1.2 m/s.
constexpr double kCycleS = 1.1;
constexpr double kWalkSpeed_mps = 1.2;
constexpr double kArmsDownRad = 80.0 * M_PI / 180.0;  // arms from the T-pose to the sides

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

// One frame's pose from three parameters: how far the arms are lowered (0..1), the gait
// amplitude (0..1) and the gait phase (rad). Local rotations R_parent_joint; conventions.md frames:
// Y up, facing +Z, +X the subject's left. rot_x(-h) swings a hanging limb forward (+Z).
struct Pose {
  std::vector<Mat3> local = std::vector<Mat3>(core::kBodyJoints, Mat3::Identity());
  Vec3 pelvis_offset_m = Vec3::Zero();  // bob and sway, added to the forward travel
};

Pose gait_pose(double arms, double amp, double phase) {
  Pose p;
  const double s = std::sin(phase);
  const double c = std::cos(phase);
  auto& L = p.local;
  // Legs: the left leg forward when sin(phase) > 0; knees flex most mid-swing (leg moving forward).
  const double hip_l = amp * 0.35 * s;
  const double hip_r = -hip_l;
  const double swing_l = std::max(0.0, c);
  const double swing_r = std::max(0.0, -c);
  L[core::kLHip] = rot_x(-hip_l);
  L[core::kRHip] = rot_x(-hip_r);
  L[core::kLKnee] = rot_x(amp * (0.08 + 0.6 * swing_l * swing_l));
  L[core::kRKnee] = rot_x(amp * (0.08 + 0.6 * swing_r * swing_r));
  // Pelvis yaw leads with the forward leg; the chest counter-rotates; a slight forward lean.
  L[core::kPelvis] = rot_y(-amp * 0.08 * s);
  L[core::kSpine1] = rot_x(amp * 0.05);
  L[core::kSpine3] = rot_y(amp * 0.12 * s);
  L[core::kNeck] = rot_y(-amp * 0.03 * s);
  // Arms: lowered from the T-pose about Z, then swung opposite to the same-side leg, elbows bent.
  const double down = arms * kArmsDownRad;
  const double swing = amp * 0.3 * s;
  L[core::kLShoulder] = rot_x(swing) * rot_z(-down);
  L[core::kRShoulder] = rot_x(-swing) * rot_z(down);
  L[core::kLElbow] = rot_y(-(arms * 0.35 + amp * 0.1 * (1.0 - s) * 0.5));
  L[core::kRElbow] = rot_y(arms * 0.35 + amp * 0.1 * (1.0 + s) * 0.5);
  p.pelvis_offset_m = Vec3(amp * 0.02 * s, amp * 0.02 * std::cos(2.0 * phase), 0.0);
  return p;
}

void put_frame(core::SmplMotion& m, int t, const Pose& pose, const Vec3& pelvis_m) {
  const auto fk = core::smpl_forward_kinematics(pose.local, pelvis_m + pose.pelvis_offset_m);
  for (int j = 0; j < core::kBodyJoints; ++j) {
    m.joints.at(t, j) = fk.p_world_m[j];
    m.rot(t, j) = fk.R_world_bone[j];
  }
}

core::SmplMotion allocate(int frames, double fps, std::string source) {
  core::SmplMotion m;
  m.fps = fps;
  m.joints = core::JointSeq(frames, core::kBodyJoints);
  m.R_world_bone.assign(static_cast<size_t>(frames) * core::kBodyJoints, Mat3::Identity());
  m.source = std::move(source);
  return m;
}

// Phase timeline of one builtin: arms(t), amp(t), phase(t) and forward speed.
struct Timeline {
  double hold_s = 0.0;  // still T-pose
  double arms_s = 0.0;  // lowering the arms
  double ramp_s = 0.0;  // gait amplitude ramp (walking starts at hold + arms)
  int cycles = 0;       // walking cycles after hold + arms
  bool arms_start_down = false;
};

core::SmplMotion build(const Timeline& tl, double fps, const std::string& name) {
  const double walk_start_s = tl.hold_s + tl.arms_s;
  const double total_s = walk_start_s + tl.cycles * kCycleS;
  const int frames = static_cast<int>(std::lround(total_s * fps)) + 1;  // the last frame closes the clip
  core::SmplMotion m = allocate(frames, fps, "builtin:" + name);
  const Vec3 rest_pelvis = core::smpl_rest_positions(core::kBodyJoints)[0];
  double z_m = 0.0;
  const double dt = 1.0 / fps;
  for (int t = 0; t < frames; ++t) {
    const double time_s = t * dt;
    const double arms = tl.arms_start_down ? 1.0 : smoothstep((time_s - tl.hold_s) / std::max(tl.arms_s, 1e-9));
    const double walk_s = time_s - walk_start_s;
    const double amp = walk_s < 0.0 ? 0.0 : (tl.ramp_s > 0.0 ? smoothstep(walk_s / tl.ramp_s) : 1.0);
    const double phase = walk_s < 0.0 ? 0.0 : 2.0 * M_PI * walk_s / kCycleS;
    if (t > 0) z_m += kWalkSpeed_mps * amp * dt;  // forward travel follows the amplitude ramp
    put_frame(m, t, gait_pose(arms, amp, phase), rest_pelvis + Vec3(0.0, 0.0, z_m));
  }
  return m;
}

}  // namespace

std::vector<std::string_view> builtin_motion_names() { return {"tpose", "walk", "tpose-then-walk"}; }

SimMotion make_builtin_motion(std::string_view name, double fps) {
  if (!(fps > 0.0)) throw std::invalid_argument("make_builtin_motion: fps must be > 0");
  SimMotion out;
  if (name == "tpose") {
    out.motion = build({10.0, 0.0, 0.0, 0, false}, fps, "tpose");
    out.cyclic = true;
  } else if (name == "walk") {
    out.motion = build({0.0, 0.0, 0.0, 10, true}, fps, "walk");
    out.cyclic = true;  // whole cycles at full amplitude: the last frame's pose is the first's
  } else if (name == "tpose-then-walk") {
    out.motion = build({kTposeHoldS, kArmsDownS, kCycleS, 8, false}, fps, "tpose-then-walk");
  } else {
    std::string known;
    for (auto n : builtin_motion_names())
      known += (known.empty() ? "" : ", ") + std::string("builtin:") + std::string(n);
    throw std::invalid_argument("unknown builtin motion 'builtin:" + std::string(name) + "' (known: " + known + ")");
  }
  return out;
}

SimMotion load_sim_motion(const std::string& spec, double fps_hint) {
  if (spec.rfind(kBuiltinPrefix, 0) == 0)
    return make_builtin_motion(std::string_view(spec).substr(kBuiltinPrefix.size()));
  SimMotion out;
  const mocap::SourceMotion src = mocap::load_motion(spec, fps_hint);
  out.motion = mocap::retarget(src);
  if (out.motion.source.empty()) out.motion.source = spec;
  return out;
}

}  // namespace ego4o::drivers::sim
