// Synthetic IMUs from an SmplMotion: site accelerations by a TransPose-style stencil, bone orientations.
#pragma once

#include <vector>

#include "pipeline/core/motion.h"
#include "pipeline/imu/tracks.h"

namespace ego4o::imu {

// Stencil span n (frames) for a source rate: the second difference uses p[t-n], p[t], p[t+n], a step
// of n / fps seconds. TransPose uses n = 4 at 60 Hz (imu-synthesis.md §2), a span of 1/15 s; ego4o
// keeps that span at every rate: n = max(1, round(fps / 15)) -> 8 at 120 Hz, 4 at 60, 2 at 30, 7 at 100.
int stencil_frames(double fps);

// Acceleration at frame t of a sampled position track, m/s^2:
//   a[t] = (p[t-m] - 2 p[t] + p[t+m]) * (fps / m)^2,  m = min(n, t, T-1-t)
// i.e. the full stencil inside and the longest symmetric stencil that fits near the ends (TransPose
// falls back to m = 1 there too, but for all 1 <= t < n). The first and last frames (m = 0) take the
// value of their neighbour (the one-sided second difference). Fewer than 3 frames: zero.
core::Vec3 stencil_acceleration(const std::vector<core::Vec3>& p_m, double fps, int n, int t);
std::vector<core::Vec3> stencil_acceleration(const std::vector<core::Vec3>& p_m, double fps, int n);

struct SynthesisOptions {
  int stencil_frames = 0;  // 0: stencil_frames(motion.fps)
};

// All five sensors at the motion's own rate (before any resampling, imu-synthesis.md §2): free
// acceleration of each site (sites.h) and R_world_sensor = R_world_bone of its bone (no mounting
// rotation; the noise model adds one). Every sample valid, nominal timestamps.
ImuTracks synthesize(const core::SmplMotion& motion, const SynthesisOptions& options = {});

}  // namespace ego4o::imu
