// The driver registry: every driver in one explicit table (STYLE.md: no self-registration).
#include "drivers/registry.h"

#include <array>

#include "drivers/replay/replay_source.h"
#include "drivers/sim/sim.h"

namespace ego4o::drivers {

namespace {

// The order here is the order `ego4o drivers` and error messages list them. A new driver adds
// one row (docs/DRIVERS.md "Writing a driver").
constexpr std::array<DriverInfo, 3> kDrivers = {{
    {"sim", DriverKind::kImu, &sim::make_sim_source, nullptr,
     "simulated wearer: builtin or mocap motion through the dataset's IMU synthesis and noise model"},
    {"replay", DriverKind::kImu, &make_replay_source, nullptr,
     "plays a recording (ego4o serve --record) with its original timestamps, at any speed"},
    {"sim-camera", DriverKind::kCamera, nullptr, &sim::make_sim_camera,
     "simulated camera: blank or test-pattern frames at a fixed rate from a fixed buffer pool"},
}};

std::string where(const DriverOptions& opt) {
  return (opt.source_file.empty() ? std::string("<string>") : opt.source_file) + ":" + std::to_string(opt.line) + ": ";
}

const DriverInfo& lookup(std::string_view name, DriverKind kind, const DriverOptions& opt) {
  const DriverInfo* d = find_driver(name);
  if (!d) {
    throw UnknownDriverError(where(opt) + "unknown " + std::string(kind_name(kind)) + " driver '" + std::string(name) +
                             "'; known: " + known_driver_names(kind));
  }
  if (d->kind != kind) {
    throw UnknownDriverError(where(opt) + "driver '" + std::string(name) + "' is a " + std::string(kind_name(d->kind)) +
                             " driver, not a " + std::string(kind_name(kind)) +
                             " one; known: " + known_driver_names(kind));
  }
  return *d;
}

}  // namespace

std::span<const DriverInfo> list_drivers() { return kDrivers; }

const DriverInfo* find_driver(std::string_view name) {
  for (const auto& d : kDrivers) {
    if (d.name == name) return &d;
  }
  return nullptr;
}

std::string known_driver_names(DriverKind kind) {
  std::string out;
  for (const auto& d : kDrivers) {
    if (d.kind != kind) continue;
    if (!out.empty()) out += ", ";
    out += d.name;
  }
  return out;
}

std::unique_ptr<ImuSource> make_imu_source(std::string_view name, const DriverOptions& opt) {
  return lookup(name, DriverKind::kImu, opt).make_imu(opt);
}

std::unique_ptr<CameraSource> make_camera_source(std::string_view name, const DriverOptions& opt) {
  return lookup(name, DriverKind::kCamera, opt).make_camera(opt);
}

}  // namespace ego4o::drivers
