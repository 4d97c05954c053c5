// The daemon's typed configuration (configs/default.yaml documents every key).
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>
#include <vector>

namespace ego4o::daemon {

struct DriverEntry {
  std::string driver;   // name in the driver registry (drivers/registry.h)
  YAML::Node options;   // driver-specific block, validated by the driver's own config loader
  int line = 0;         // where it was declared, for the driver's error messages
};

struct ModelSection {
  std::string dir = "models/default";
  int threads = 2;  // torch intra-op threads; the machine has 2 cores
};

struct StreamSection {
  double model_rate_hz = 30.0;   // the model's frame rate (conventions.md)
  int window_tokens = 37;        // token steps in the sliding window (148 frames)
  double stale_after_s = 0.5;    // a sensor silent for longer is masked out
  int ring_capacity = 1024;      // samples per sensor ring buffer
};

struct PublishSection {
  std::string pub_endpoint = "tcp://127.0.0.1:5555";
  std::string control_endpoint = "tcp://127.0.0.1:5556";
  int send_hwm = 1000;         // messages queued per subscriber before ZeroMQ drops
  double status_period_s = 1.0;
  bool publish_imu = false;
};

struct DaemonConfig {
  std::string source_file;
  std::string log_level = "info";
  ModelSection model;
  StreamSection stream;
  PublishSection publish;
  std::vector<DriverEntry> imu;
  std::vector<DriverEntry> camera;
  std::string description;  // initial motion description text
};

// Throws core::ConfigError naming file, line and key.
DaemonConfig load_daemon_config(const std::string& path);
DaemonConfig parse_daemon_config(const std::string& yaml_text, const std::string& name = "<string>");

}  // namespace ego4o::daemon
