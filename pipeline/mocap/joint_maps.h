// The source-skeleton -> SMPL-22 joint maps, one per skeleton flavour (tables in docs/DATA.md).
#pragma once

#include <array>
#include <span>
#include <string_view>

#include "pipeline/core/rotation.h"
#include "pipeline/core/skeleton.h"
#include "pipeline/mocap/mocap.h"

namespace ego4o::mocap::maps {

// Where an SMPL joint sits and which source rotation it follows:
//   p = p_src(a) + f * (p_src(b) - p_src(a)), with b empty (f = 0) or a child of a, so the point is rigid in a's
//   frame (SourceMotion convention: p(b) - p(a) = R(a) * offset(b)); "#root" names the source root.
//   R_world_bone = A * R_src(driver) * T * A^T * Q (driver empty: a), where T is identity unless twist_from
//   names a joint further down the limb: then T is the twist, about the bone, of R_src(driver)^T R_src(twist_from).
//   Forearms use it: converters put pronation in different segments (CMU: a separate lwrist segment; Daz, Max:
//   the hand), and a watch on the distal forearm turns with it.
//   rig_axis ('x', 'y' or 'z'): an axis of the driver's own frame that the rig keeps anatomically fixed, which
//   then sets the twist of the reference instead of the smallest swing: the knee or elbow hinge for thighs,
//   shins, upper arms and forearms, the forward axis for head and pelvis. Only for rigs whose rest is no pose.
struct SmplJointSpec {
  std::string_view a;
  std::string_view b = {};
  double f = 0.0;
  std::string_view driver = {};
  std::string_view twist_from = {};
  char rig_axis = 0;
};

enum class Reference {
  kRest,  // the zero-motion pose is a standing pose (T-pose or close): Q from the rest offsets
  // The zero-motion pose is not a body pose (joint orients baked into the channels): Q from the clip's most
  // neutral standing frame (legs and arms straight down, spine and neck straight up).
  kNeutralFrame,
};

struct JointMap {
  std::string_view name;
  std::string_view sources;  // which files use it
  std::array<SmplJointSpec, core::kBodyJoints> joints;
  Reference reference = Reference::kRest;
  int leading_frames = 0;  // frames the converter prepended (a T-pose and the blend out of it): dropped
  // Source axes -> ours (row-major); identity for every source here (all are Y up, +X left, +Z forward).
  std::array<double, 9> A = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  // Optional extra test on the skeleton (variants that share joint names).
  bool (*accepts)(const SourceMotion&) = nullptr;
};

// All maps, in the order they are tried.
std::span<const JointMap> all();

}  // namespace ego4o::mocap::maps
