// The driver registry: one explicit, ordered table of every driver (name, kind, factory, description).
#pragma once

#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>

#include "drivers/driver.h"

namespace ego4o::drivers {

enum class DriverKind { kImu, kCamera };

constexpr std::string_view kind_name(DriverKind k) { return k == DriverKind::kImu ? "imu" : "camera"; }

using ImuFactory = std::unique_ptr<ImuSource> (*)(const DriverOptions&);
using CameraFactory = std::unique_ptr<CameraSource> (*)(const DriverOptions&);

// One row of the table. Exactly one factory is set, the one of `kind`.
struct DriverInfo {
  std::string_view name;
  DriverKind kind;
  ImuFactory make_imu;
  CameraFactory make_camera;
  std::string_view description;
};

// Unknown driver names, or a driver of the wrong kind (an IMU driver under `camera:`).
// The message lists the known drivers of the wanted kind.
class UnknownDriverError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Every driver, in the order `ego4o drivers` lists them (registry.cpp).
std::span<const DriverInfo> list_drivers();

// nullptr when unknown.
const DriverInfo* find_driver(std::string_view name);

// Look up and construct. Throw UnknownDriverError (unknown name / wrong kind; the message names
// source_file:line and the known drivers) or core::ConfigError (bad options).
std::unique_ptr<ImuSource> make_imu_source(std::string_view name, const DriverOptions& opt);
std::unique_ptr<CameraSource> make_camera_source(std::string_view name, const DriverOptions& opt);

// "sim, replay" for the given kind: for error messages and help text.
std::string known_driver_names(DriverKind kind);

}  // namespace ego4o::drivers
