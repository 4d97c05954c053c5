// ImuTracks allocation, checks and whole-clip edits.
#include "pipeline/imu/tracks.h"

#include <stdexcept>
#include <string>

#include "pipeline/core/clock.h"

namespace ego4o::imu {

int64_t nominal_t_ns(int k, double fps) { return core::s_to_ns(static_cast<double>(k) / fps); }

ImuTracks ImuTracks::allocate(double fps, int frames) {
  if (!(fps > 0.0) || frames < 0) throw std::invalid_argument("ImuTracks::allocate: fps must be > 0 and frames >= 0");
  ImuTracks out;
  out.fps = fps;
  out.frames = frames;
  for (auto& s : out.sensor) {
    s.t_ns.resize(frames);
    for (int k = 0; k < frames; ++k) s.t_ns[k] = nominal_t_ns(k, fps);
    s.acc_world_mps2.assign(frames, core::Vec3::Zero());
    s.R_world_sensor.assign(frames, core::Mat3::Identity());
    s.valid.assign(frames, 1);
  }
  return out;
}

void check_tracks(const ImuTracks& tracks) {
  if (!(tracks.fps > 0.0)) throw std::invalid_argument("ImuTracks: fps must be > 0");
  const size_t n = static_cast<size_t>(tracks.frames);
  for (int s = 0; s < core::kNumImuLocations; ++s) {
    const auto& tr = tracks.sensor[s];
    const std::string who = "ImuTracks sensor " + std::string(core::kImuLocationCodes[s]);
    if (tr.t_ns.size() != n || tr.acc_world_mps2.size() != n || tr.R_world_sensor.size() != n || tr.valid.size() != n) {
      throw std::invalid_argument(who + ": track sizes differ from frames = " + std::to_string(n));
    }
    for (size_t k = 1; k < n; ++k) {
      if (tr.t_ns[k] <= tr.t_ns[k - 1]) {
        throw std::invalid_argument(who + ": timestamps not increasing at sample " + std::to_string(k));
      }
    }
  }
}

void drop_sample(SensorTrack& track, int k) {
  track.valid[k] = 0;
  track.acc_world_mps2[k].setZero();
  track.R_world_sensor[k].setZero();
}

void zero_absent(ImuTracks& tracks, core::ImuMask present) {
  for (int s = 0; s < core::kNumImuLocations; ++s) {
    if (present & (1u << s)) continue;
    for (int k = 0; k < tracks.frames; ++k) drop_sample(tracks.sensor[s], k);
  }
}

void rotate_world_yaw(ImuTracks& tracks, double yaw_rad) {
  const core::Mat3 R = core::rot_y(yaw_rad);
  for (auto& tr : tracks.sensor) {
    for (int k = 0; k < tracks.frames; ++k) {
      if (!tr.valid[k]) continue;
      tr.acc_world_mps2[k] = R * tr.acc_world_mps2[k];
      tr.R_world_sensor[k] = R * tr.R_world_sensor[k];
    }
  }
}

}  // namespace ego4o::imu
