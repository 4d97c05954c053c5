// Motions for the simulated wearer: procedural builtins (no data needed) and mocap files.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "pipeline/core/motion.h"

namespace ego4o::drivers::sim {

struct SimMotion {
  core::SmplMotion motion;  // SMPL-22, Y up, floor at 0, R_world_bone identity in the T-pose
  // The last frame repeats the first (a whole number of gait cycles): when looping, the player
  // skips the repeated sample so the seam is seamless.
  bool cyclic = false;
};

// Names after "builtin:", in the order the docs list them.
std::vector<std::string_view> builtin_motion_names();

// Procedural motions built with core::smpl_forward_kinematics at `fps`:
//  "tpose":            a still T-pose (10 s)
//  "walk":             walking with arm swing along +Z, 1.2 m/s, gait cycle 1.1 s, 10 cycles, cyclic
//  "tpose-then-walk":  3.5 s still T-pose (for the daemon's calibration, imu-synthesis.md §5), 1 s
//                      lowering the arms, then walking whose amplitude ramps up over the first cycle (8 cycles)
// Throws std::invalid_argument naming the known builtins.
SimMotion make_builtin_motion(std::string_view name, double fps = 60.0);

// Phase boundaries of "tpose-then-walk", for tests and docs.
constexpr double kTposeHoldS = 3.5;
constexpr double kArmsDownS = 1.0;

// "builtin:<name>", or a mocap file loaded with mocap::load_motion and mocap::retarget (fps_hint
// > 0 overrides the file's rate). Throws std::runtime_error / mocap::ParseError naming the file.
SimMotion load_sim_motion(const std::string& spec, double fps_hint = 0.0);

}  // namespace ego4o::drivers::sim
