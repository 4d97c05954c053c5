// Conversions between the raw specific force a device reports and the free world acceleration (conventions.md "IMUs").
#pragma once

#include "pipeline/core/rotation.h"

namespace ego4o::imu {

// Standard gravity as ego4o uses it everywhere (conventions.md): g_world = (0, -9.81, 0), Y up.
constexpr double kGravity_mps2 = 9.81;
inline core::Vec3 gravity_world_mps2() { return core::Vec3(0.0, -kGravity_mps2, 0.0); }

// Free acceleration (gravity removed, world frame) -> the specific force an accelerometer measures
// in its own frame: f_sensor = R_world_sensor^T (a_world - g_world). A sensor at rest reads +9.81
// m/s^2 along its axis that points up.
inline core::Vec3 free_to_specific_force(const core::Vec3& acc_world_mps2, const core::Mat3& R_world_sensor) {
  return R_world_sensor.transpose() * (acc_world_mps2 - gravity_world_mps2());
}

// The inverse, as drivers apply it to raw samples: a_world = R_world_sensor f_sensor + g_world.
inline core::Vec3 specific_force_to_free(const core::Vec3& f_sensor_mps2, const core::Mat3& R_world_sensor) {
  return R_world_sensor * f_sensor_mps2 + gravity_world_mps2();
}

}  // namespace ego4o::imu
