// Resampling ImuTracks onto a regular grid at another rate, bridging short dropouts.
#pragma once

#include "pipeline/imu/tracks.h"

namespace ego4o::imu {

struct ResampleOptions {
  // Two valid samples further apart than this (in their own timestamps) are not interpolated
  // between: output samples inside such a gap are dropped (valid 0, zeros). The limit is never
  // below 1.5 input periods, so an input with no dropouts is always bridged.
  double max_gap_s = 0.1;
};

// Output sample k is at nominal time k / fps (no jitter), k = 0 .. floor(duration * fps) with
// duration = (frames - 1) / in.fps. Each sensor is interpolated using its own (possibly jittered)
// timestamps and only its valid samples: acceleration linearly, orientation by slerp. Before the
// first / after the last valid sample the nearest one is held for up to max_gap_s / 2.
ImuTracks resample(const ImuTracks& in, double fps, const ResampleOptions& options = {});

}  // namespace ego4o::imu
