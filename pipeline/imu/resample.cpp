// Resampling of IMU tracks: linear acceleration, slerped orientation, dropout-aware.
#include "pipeline/imu/resample.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pipeline/core/clock.h"

namespace ego4o::imu {

ImuTracks resample(const ImuTracks& in, double fps, const ResampleOptions& options) {
  check_tracks(in);
  if (!(fps > 0.0)) throw std::invalid_argument("resample: fps must be > 0");
  if (in.frames == 0) return ImuTracks::allocate(fps, 0);
  const double duration_s = (in.frames - 1) / in.fps;
  const int out_frames = static_cast<int>(std::floor(duration_s * fps + 1e-9)) + 1;
  ImuTracks out = ImuTracks::allocate(fps, out_frames);
  const int64_t max_gap_ns = core::s_to_ns(std::max(options.max_gap_s, 1.5 / in.fps));

  for (int s = 0; s < core::kNumImuLocations; ++s) {
    const SensorTrack& src = in.sensor[s];
    SensorTrack& dst = out.sensor[s];
    std::vector<int> v;  // valid input samples, in time order
    for (int k = 0; k < in.frames; ++k) {
      if (src.valid[k]) v.push_back(k);
    }
    size_t j = 0;  // v[j] is the last valid sample at or before the output time
    for (int k = 0; k < out_frames; ++k) {
      const int64_t t = dst.t_ns[k];
      if (v.empty()) {
        drop_sample(dst, k);
        continue;
      }
      while (j + 1 < v.size() && src.t_ns[v[j + 1]] <= t) ++j;
      const int i0 = v[j];
      const int64_t t0 = src.t_ns[i0];
      if (t < t0 || j + 1 == v.size() || t == t0) {
        // Before the first, after the last or exactly on a sample: hold it if it is near enough.
        if (std::llabs(t - t0) * 2 > max_gap_ns) {
          drop_sample(dst, k);
          continue;
        }
        dst.acc_world_mps2[k] = src.acc_world_mps2[i0];
        dst.R_world_sensor[k] = src.R_world_sensor[i0];
        continue;
      }
      const int i1 = v[j + 1];
      const int64_t t1 = src.t_ns[i1];
      if (t1 - t0 > max_gap_ns) {
        drop_sample(dst, k);
        continue;
      }
      const double u = static_cast<double>(t - t0) / static_cast<double>(t1 - t0);
      dst.acc_world_mps2[k] = (1.0 - u) * src.acc_world_mps2[i0] + u * src.acc_world_mps2[i1];
      const core::Quat q =
          core::slerp(core::matrix_to_quat(src.R_world_sensor[i0]), core::matrix_to_quat(src.R_world_sensor[i1]), u);
      dst.R_world_sensor[k] = core::quat_to_matrix(q);
    }
  }
  return out;
}

}  // namespace ego4o::imu
