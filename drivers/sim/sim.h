// The simulated wearer (`sim`) and simulated camera (`sim-camera`): config structs and factories.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "drivers/driver.h"
#include "pipeline/core/imu_location.h"
#include "pipeline/imu/noise.h"

namespace ego4o::drivers::sim {

// What the accelerometer channel carries (stream::ImuSample::acc_includes_gravity).
enum class AccOutput {
  kSpecificForce,     // "specific_force": f_sensor incl. gravity, sensor frame (most devices)
  kFreeAcceleration,  // "free": gravity removed, device world frame (e.g. Xsens DOT)
};

// A sensor that vanishes at `at_s` (stream time since start, across loops) and comes back after `for_s`.
struct SimDisconnect {
  core::ImuLocation location = core::ImuLocation::LW;
  double at_s = 0.0;
  double for_s = 1.0;
};

// `samples` consecutive samples lost from `at_s` on: the sequence number skips them (a radio loss).
struct SimDropout {
  core::ImuLocation location = core::ImuLocation::LW;
  double at_s = 0.0;
  int samples = 1;
};

// Options of the `sim` driver (docs/DRIVERS.md "sim"; configs/default.yaml shows them).
struct SimConfig {
  std::vector<core::ImuLocation> locations = {core::ImuLocation::H, core::ImuLocation::LW, core::ImuLocation::RW,
                                              core::ImuLocation::LP, core::ImuLocation::RP};
  double rate_hz = 60.0;                           // device sample rate
  std::string motion = "builtin:tpose-then-walk";  // builtin:<name> or a mocap file (pipeline/mocap load_motion)
  double motion_fps = 0.0;                         // mocap files only: overrides the file's rate (load_motion fps_hint)
  bool loop = true;                                // repeat the clip
  imu::NoiseConfig noise;                          // `noise: off`, `noise: on`, or a mapping of NoiseConfig keys
  uint64_t seed = 1;                               // noise draws (per clip and sensor, as the dataset builder)
  double timestamp_jitter_ms = 0.0;                // extra host-stamp jitter (transport), std; clamped to 0.45 periods
  std::vector<SimDropout> dropouts;
  std::vector<SimDisconnect> disconnects;  // key `disconnect`
  double speed = 1.0;                      // 1 real time, 2 twice as fast, 0 as fast as possible (virtual clock)
  double duration_s = 0.0;                 // stop after this much stream time; 0 = the clip once (loop off) or forever
  AccOutput acc = AccOutput::kSpecificForce;
  double world_yaw_deg = 0.0;       // yaw of the device's world about +Y relative to ours (calibration removes it)
  bool gyro = true;                 // report gyro_radps (true angular rate in the sensor frame + white noise)
  double gyro_noise_radps = 0.005;  // per-sample std per axis (with noise on)
  double device_tick_hz = 1e6;      // the device clock: a free-running tick counter ...
  int device_tick_bits = 32;        // ... of this width (rolls over; the driver unwraps it, core::TickUnwrapper)
  uint64_t device_tick_start = 0;   // tick value at stream time 0 (set near 2^bits to test a rollover)
  uint32_t sensor_id_base = 1;      // sensor_id = base + location index

  void validate() const;  // throws std::invalid_argument naming the field
};

// Fills a SimConfig from an `options:` block; throws core::ConfigError naming file:line:key
// (unknown keys included).
SimConfig load_sim_config(const DriverOptions& opt);

// The registry's factory (load_sim_config, then the source). Throws core::ConfigError, or
// std::runtime_error when the motion cannot be loaded (the message names the file).
std::unique_ptr<ImuSource> make_sim_source(const DriverOptions& opt);
// Direct construction, e.g. in tests. `clock` (not owned) replaces the one `speed` picks.
std::unique_ptr<ImuSource> make_sim_source(const SimConfig& cfg, Clock* clock = nullptr);

// ---------------------------------------------------------------------------------------------
enum class CameraPattern {
  kBlank,   // "blank": all zero
  kBars,    // "bars": fixed vertical grey bars
  kMoving,  // "moving": bars shifted by the frame's seq, so each frame differs (and says which it is)
};

// Options of the `sim-camera` driver.
struct SimCameraConfig {
  uint32_t camera_id = 0;
  double rate_hz = 30.0;
  uint32_t width = 320;
  uint32_t height = 240;
  stream::PixelFormat format = stream::PixelFormat::kGray8;  // "gray8" | "rgb8"
  CameraPattern pattern = CameraPattern::kMoving;
  size_t pool_buffers = 4;  // fixed BufferPool; a frame is dropped (counted) when every buffer is in use
  double speed = 1.0;
  double duration_s = 0.0;  // 0 = forever

  void validate() const;
};

SimCameraConfig load_sim_camera_config(const DriverOptions& opt);
std::unique_ptr<CameraSource> make_sim_camera(const DriverOptions& opt);
std::unique_ptr<CameraSource> make_sim_camera(const SimCameraConfig& cfg, Clock* clock = nullptr);

}  // namespace ego4o::drivers::sim
