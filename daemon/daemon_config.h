// The daemon's typed configuration (configs/default.yaml documents every key).
#pragma once

#include <yaml-cpp/yaml.h>

#include <optional>
#include <string>
#include <vector>

namespace ego4o::daemon {

struct DriverEntry {
  std::string driver;  // name in the driver registry (drivers/registry.h)
  YAML::Node options;  // driver-specific block, validated by the driver's own config loader
  int line = 0;        // where it was declared, for the driver's error messages
};

struct ModelSection {
  std::string dir = "models/default";  // relative to the working directory
  int dir_line = 0;                    // where `dir` was given (0: the default), for errors about it
  int threads = 1;  // torch intra-op threads: 1 measured faster than 2 on the 2-core machine (docs/PERFORMANCE.md)
  // Which PoseEstimator the daemon runs (daemon/runtime/estimators.h's table): "capture" (the
  // trained model in `dir`, libtorch) or "kinematic" (no model: rest pose, sensor bones follow the IMUs).
  // configs/default.yaml names "capture" (the shipped model); a config that names none gets the model-free one.
  std::string kind = "kinematic";
  // Decode only the codes the newest frames depend on (capture kind; stream::EstimatorSpec::incremental).
  bool incremental = true;
  // How the encoder's logits become decoder latents: argmax (conventions.md: deterministic) or expected
  // (softmax-weighted codes; the shipped model is 20-40 mm closer with it, docs/RESULTS.md).
  std::string decoding = "expected";
};

// The calibration pose and stillness thresholds (stream::CalibrationConfig, imu-synthesis.md §5).
struct CalibrationSection {
  std::string pose = "tpose";                // tpose | npose (arms down)
  double window_s = 3.0;                     // still this long
  double acc_std_max_mps2 = 0.25;            // per-axis std over the window
  double gyro_max_radps = 0.2;               // peak |gyro| over the window
  double orientation_spread_max_rad = 0.05;  // max angle of any sample from the window mean
  std::vector<std::string> required;         // location codes that must be present (empty: any present)
  double timeout_s = 30.0;                   // a requested calibration fails after this long
  std::string heading_sensor = "H";          // whose forward axis fixes the heading
  std::vector<double> device_world_up;       // [x, y, z] of the device world's up; empty: from gravity
  double snap_up_to_axis_deg = 5.0;
  bool remove_acc_bias = true;
  double gravity_mps2 = 9.81;
  bool at_start = true;  // wait for the pose as soon as the daemon starts
};

struct StreamSection {
  double model_rate_hz = 30.0;  // the model's frame rate (conventions.md)
  int window_tokens = 37;       // token steps in the sliding window (148 frames)
  double stale_after_s = 0.5;   // a sensor silent for longer is masked out
  int ring_capacity = 1024;     // samples per sensor ring buffer
  double max_latency_s = 0.1;   // a frame is emitted at the latest this long after its time (Resampler)
  int max_backlog_frames = 90;  // the resampler skips older frames beyond this backlog (counted)
  int inference_queue = 16;     // token steps queued for the inference thread
  // true: lossless and clock-free, so the output is a function of the input samples only: rings,
  // the inference queue and the recording queue block the producer instead of dropping, and the
  // resampler follows the data clock only (no wall-clock silence fallback). `ego4o replay` and
  // runs with speed-0 sources set it; a live device should not (it cannot wait).
  bool deterministic = false;
  CalibrationSection calibration;
};

struct PublishSection {
  std::string pub_endpoint = "tcp://127.0.0.1:5555";
  std::string control_endpoint = "tcp://127.0.0.1:5556";
  int send_hwm = 1000;  // messages queued per subscriber before ZeroMQ drops
  double status_period_s = 1.0;
  bool publish_imu = false;
  int num_joints = 22;        // 22 or 24 (hands copied from the wrists) local rotations per pose
  int queue_capacity = 4096;  // messages queued for the publisher thread (drop-oldest, counted)
  bool nodrop =
      false;  // ZMQ_XPUB_NODROP: a full subscriber makes sends fail (counted) instead of silent per-subscriber drops
  int linger_ms = 100;             // PUB close waits at most this long for queued messages (control: 0)
  int wait_for_subscribers = 0;    // start the drivers only after this many subscriptions arrived ...
  double wait_timeout_s = 10.0;    // ... or this long passed
  int max_request_bytes = 65536;   // larger control requests are answered with an error (counted)
  double control_timeout_s = 2.0;  // a command the pipeline has not taken by then is withdrawn, answered "busy"
};

// Recording (docs/RECORDING.md): what `start_recording` and `ego4o record` write.
struct RecordSection {
  std::string path;                // non-empty: record from the start of `serve` into this file
  std::string dir = "recordings";  // where start_recording with an empty path puts a timestamped file
  int queue_capacity = 16384;  // records queued for the writer thread (drop-newest counted; blocks when deterministic)
  double flush_interval_s = 0.5;
  int flush_records = 1000;
  bool sync = false;  // fdatasync each chunk (survives power loss)
};

// The values of log_level and `serve --log-level` (spdlog's names; spdlog reads any other name as "off").
inline const std::vector<std::string> kLogLevels = {"trace", "debug", "info", "warn", "error", "off"};

struct DaemonConfig {
  std::string source_file;
  std::string log_level = "info";  // one of kLogLevels
  ModelSection model;
  StreamSection stream;
  PublishSection publish;
  std::vector<DriverEntry> imu;
  std::vector<DriverEntry> camera;
  std::string description;  // initial motion description text
  RecordSection record;
  std::string yaml_text;  // the configuration text as loaded (written into recordings)
};

// What is wrong with a ZeroMQ endpoint, empty when nothing is: a tcp port must be *, 0 (both: any free port)
// or 1-65535 (ZeroMQ wraps 99999 to 34463 and binds that without a word).
std::string endpoint_problem(const std::string& endpoint);

struct EndpointProblem {
  std::string key;  // "pub_endpoint" or "control_endpoint"
  std::string what;
};
// The first problem with the two endpoints, each alone (endpoint_problem) and as a pair: on one ipc path the
// second bind silently takes the socket from the first. The config loader and the --pub/--control overrides
// both check through this.
std::optional<EndpointProblem> publish_endpoints_problem(const PublishSection& publish);

// Throws core::ConfigError naming file, line and key.
DaemonConfig load_daemon_config(const std::string& path);
DaemonConfig parse_daemon_config(const std::string& yaml_text, const std::string& name = "<string>");

}  // namespace ego4o::daemon
