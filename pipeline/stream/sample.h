// What drivers emit: one IMU sample (ImuSample) and one camera frame's metadata (CameraFrame).
#pragma once

#include <cstdint>
#include <optional>

#include "pipeline/core/imu_location.h"
#include "pipeline/core/rotation.h"
#include "pipeline/stream/frame_pool.h"

namespace ego4o::stream {

using core::Quat;
using core::Vec3;

// Bits of ImuSample::flags. A driver sets what it knows; the pipeline counts them, never trusts
// a flagged value more than an unflagged one. Ids are never reused (STYLE.md, SlimeVR habit).
enum ImuSampleFlag : uint32_t {
  kImuOutOfOrder = 1u << 0,   // the device clock stepped back (core::TickUnwrapper said so)
  kImuClockReset = 1u << 1,   // the device clock restarted; device_t_ns is not comparable to before
  kImuSaturated = 1u << 2,    // the accelerometer or gyro hit its range
  kImuSynthetic = 1u << 3,    // produced by the simulator or a replay, not a live device
  kImuLowAccuracy = 1u << 4,  // the device's own fusion reports poor accuracy (e.g. magnetometer)
};

// One IMU reading as the device reports it, converted to SI units by the driver and nothing more
// (no calibration, no world change): conventions.md "IMUs, simulated and real".
//
// Time: `host_t_ns` is the moment of measurement on the host steady clock (core::now_ns()); a
// driver maps device time there once (core::DeviceClockMapper), or uses the arrival time when the
// device has no clock. Everything downstream (resampling, recording order) uses host_t_ns.
// `device_t_ns` is the device's own time line (unwrapped, ns since its first tick), kept for
// diagnosis and for recordings; `seq` is the driver's per-sensor sample counter (gaps = losses).
//
// Acceleration, two forms (`acc_includes_gravity` says which):
//  true:  specific force in the SENSOR frame, f_sensor = R_world_sensor^T (a_world - g_world),
//         g_world = (0, -9.81, 0) in a Y-up world: a sensor at rest reads +9.81 m/s² along its up
//         axis. This is what accelerometers measure and what most devices send.
//  false: free acceleration (gravity removed) in the DEVICE WORLD frame, the frame of
//         q_world_sensor, as some fusion devices send.
//
// Orientation: `q_world_sensor` maps sensor coordinates into the device's own world frame (the
// frame of its fusion filter; its up axis and heading are the device's, not ego4o's: calibration
// maps it to the model world). `gyro_radps` is the angular rate in the sensor frame. Either may be
// absent; the pipeline needs q_world_sensor to produce a bone orientation (integrating the gyro is
// the driver's job, where the device lacks fusion), and uses the gyro only to detect stillness.
struct ImuSample {
  core::ImuLocation location = core::ImuLocation::H;
  uint32_t sensor_id = 0;  // the driver's id of the physical sensor (stable across reconnects)
  int64_t device_t_ns = 0;
  int64_t host_t_ns = 0;
  uint64_t seq = 0;
  Vec3 acc_mps2 = Vec3::Zero();
  bool acc_includes_gravity = true;
  std::optional<Quat> q_world_sensor;  // unit, (w, x, y, z)
  std::optional<Vec3> gyro_radps;
  uint32_t flags = 0;  // ImuSampleFlag bits
};

// Pixel layouts a camera driver may hand over; values are stored in recordings, never reused.
enum class PixelFormat : uint32_t { kUnknown = 0, kGray8 = 1, kRgb8 = 2, kBgr8 = 3, kYuyv = 4, kNv12 = 5, kJpeg = 6 };

// One camera frame: its metadata by value and its pixels in a pooled buffer (frame_pool.h), so
// copying a CameraFrame through queues never copies pixels and a buffer returns to its pool when
// the last holder drops it. Timestamps follow ImuSample (host_t_ns = exposure time on the host
// clock where known, else arrival). Recordings keep the metadata only.
struct CameraFrame {
  uint32_t camera_id = 0;
  int64_t device_t_ns = 0;
  int64_t host_t_ns = 0;
  uint64_t seq = 0;
  uint32_t width = 0;
  uint32_t height = 0;
  uint32_t stride_bytes = 0;  // bytes per row (0 for compressed formats)
  PixelFormat format = PixelFormat::kUnknown;
  uint32_t flags = 0;
  PooledBuffer pixels;  // may be empty (metadata only, e.g. from a recording)
};

}  // namespace ego4o::stream
