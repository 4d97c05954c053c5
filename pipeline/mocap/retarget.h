// Retargeting of an imported source skeleton to SMPL-22 (core::SmplMotion), and resampling to another rate.
#pragma once

#include <string>

#include "pipeline/core/motion.h"
#include "pipeline/mocap/mocap.h"

namespace ego4o::mocap {

// What retarget() decided, for logs and the dataset manifest.
struct RetargetInfo {
  std::string joint_map;   // e.g. "cmu-asf", "cmu-bvh-daz" (docs/DATA.md lists them)
  std::string reference;   // "rest" (the zero-motion pose stands) or "frame N" (the most neutral frame; output index)
  int dropped_frames = 0;  // leading frames left out (the T-pose frame 0 the Daz conversion adds)
  double floor_y_m = 0.0;  // subtracted from every y: the lowest ankle/foot joint over the clip
};

// Source rate in, source rate out (the IMU synthesis runs here, before resample()). Output: metres, Y up,
// +X the subject's left and +Z forward in the source's rest pose, floor at y = 0; R_world_bone(t, j) is
// identity for every joint when the subject stands in the SMPL T-pose (conventions.md), built as
//   R_world_bone(t, j) = A * R_src(t, driver(j)) * A^T * Q_j,
// with A the source-to-ours axis change and Q_j fixed from the reference pose so that R_world_bone(j) maps
// each SMPL rest bone direction of j onto the source's (docs/DATA.md, "Rotations").
// Throws std::runtime_error when no joint map fits the source's joint names.
core::SmplMotion retarget(const SourceMotion& src, RetargetInfo* info = nullptr);

// Positions linearly interpolated, rotations slerped, on the grid t_k = k / fps inside the clip. A target
// rate equal to the source's returns the motion unchanged.
core::SmplMotion resample(const core::SmplMotion& m, double fps = 30.0);

// The joint map retarget() would use for this source, or "" if none fits.
std::string find_joint_map(const SourceMotion& src);

// Agreement of rotations and positions for the bone parent(child) -> child: the angle between
// R_world_bone(parent) * (SMPL rest direction of the bone) and the bone's direction from the positions.
struct AxisError {
  double mean_deg = 0.0;
  double max_deg = 0.0;
};
AxisError bone_axis_error(const core::SmplMotion& m, int child);

}  // namespace ego4o::mocap
