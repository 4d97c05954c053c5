// The simulated wearer's sample generator: true signals of a motion at the device rate, plus the sensor model.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "drivers/driver.h"
#include "drivers/sim/motion_source.h"
#include "drivers/sim/sim.h"
#include "pipeline/core/clock.h"
#include "pipeline/imu/noise.h"
#include "pipeline/imu/tracks.h"

namespace ego4o::drivers::sim {

// Everything one device tick produced. Events precede the samples they concern.
struct TickOutput {
  std::vector<DriverEvent> events;
  std::vector<stream::ImuSample> samples;
  uint64_t drops = 0;  // samples the sensors took but "lost" (dropouts, noise-model drops)
  uint64_t disconnects = 0;
  uint64_t reconnects = 0;
  void clear() {
    events.clear();
    samples.clear();
    drops = disconnects = reconnects = 0;
  }
};

// Deterministic and single-threaded (the source's reader thread owns it). The true signals are
// made the way the dataset builder makes them (pipeline/dataset/builder.cpp): imu::synthesize at
// the motion's own rate, imu::resample to the device rate; then each sample goes through
// imu::SensorNoise::step, the per-sample form of imu::apply_noise, so a live sim and a dataset
// clip share one sensor model (docs/DATA.md "IMU noise model").
class Wearer {
 public:
  Wearer(const SimConfig& cfg, SimMotion motion);

  // Device ticks in one pass of the clip (after removing a cyclic clip's repeated last sample
  // when looping).
  int64_t clip_ticks() const { return clip_ticks_; }
  // Stream time of tick k: k / rate_hz, in ns.
  int64_t tick_time_ns(int64_t k) const;
  // Ticks in the whole run: duration_s or one pass (loop off); -1 = forever.
  int64_t total_ticks() const;

  // Tick k (call with k = 0, 1, 2, ... in order). host_t_ns of samples and events is
  // t0_ns + tick_time_ns(k) (+ stamp error); `source` names the events.
  void tick(int64_t k, int64_t t0_ns, const std::string& source, TickOutput& out);
  // The largest stamp error either way (0.45 sample periods).
  int64_t max_stamp_error_ns() const { return core::s_to_ns(jitter_max_s_); }

  const std::vector<ImuSensorInfo>& sensors() const { return sensors_; }
  const imu::ImuTracks& true_tracks() const { return truth_; }  // device rate, no noise

 private:
  struct Sensor {
    Sensor(core::ImuLocation loc, uint32_t id, const SimConfig& cfg);
    core::ImuLocation location;
    uint32_t sensor_id = 0;
    imu::SensorNoise noise;
    imu::Rng jitter_rng;
    imu::Rng gyro_rng;
    core::TickUnwrapper unwrap;
    std::vector<core::Vec3> gyro_bone_radps;  // true angular rate, bone frame, per clip tick
    uint64_t seq = 0;
    bool seen = false;  // kConnected sent once
    bool connected = true;
    int dropout_left = 0;     // samples still to lose from the current scheduled dropout
    size_t next_dropout = 0;  // index into the sensor's dropouts (sorted by time)
    std::vector<SimDropout> dropouts;
  };

  bool disconnected_at(core::ImuLocation l, double t_s) const;

  SimConfig cfg_;
  imu::ImuTracks truth_;
  int64_t clip_ticks_ = 0;
  core::Mat3 R_devworld_world_;  // the device world's yaw (SimConfig::world_yaw_deg)
  uint64_t tick_mask_ = 0;
  double jitter_max_s_ = 0.0;
  std::vector<Sensor> sensor_;
  std::vector<ImuSensorInfo> sensors_;
};

}  // namespace ego4o::drivers::sim
