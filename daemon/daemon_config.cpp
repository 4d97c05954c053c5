// Loading and validating the daemon configuration.
#include "daemon/daemon_config.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "pipeline/core/config.h"
#include "pipeline/core/imu_location.h"
#include "pipeline/core/utf8.h"

namespace ego4o::daemon {

std::string endpoint_problem(const std::string& endpoint) {
  if (endpoint.empty()) return "must not be empty";
  if (endpoint.rfind("tcp://", 0) != 0) return "";  // ipc, inproc, ...: ZeroMQ's own bind error says what is wrong
  const auto colon = endpoint.rfind(':');
  if (colon < 6) return "'" + endpoint + "' has no port (tcp://HOST:PORT)";
  const std::string port = endpoint.substr(colon + 1);
  if (port == "*") return "";
  int value = -1;
  const auto r = std::from_chars(port.data(), port.data() + port.size(), value);
  if (port.empty() || r.ec != std::errc() || r.ptr != port.data() + port.size() || value < 0 || value > 65535) {
    return "'" + endpoint + "': the port must be 1-65535, or 0 or * for any free port";
  }
  return "";
}

std::optional<EndpointProblem> publish_endpoints_problem(const PublishSection& publish) {
  if (auto why = endpoint_problem(publish.pub_endpoint); !why.empty()) return EndpointProblem{"pub_endpoint", why};
  if (auto why = endpoint_problem(publish.control_endpoint); !why.empty()) {
    return EndpointProblem{"control_endpoint", why};
  }
  const auto any_port = [](const std::string& e) {
    return e.rfind("tcp://", 0) == 0 && (e.ends_with(":0") || e.ends_with(":*"));
  };
  if (publish.pub_endpoint == publish.control_endpoint && !any_port(publish.pub_endpoint)) {
    return EndpointProblem{"control_endpoint", "is '" + publish.control_endpoint +
                                                   "', the same as pub_endpoint: the daemon needs two sockets"};
  }
  return std::nullopt;
}

namespace {

std::vector<DriverEntry> read_drivers(core::ConfigReader& r, const std::string& key) {
  std::vector<DriverEntry> out;
  for (auto& d : r.sequence(key)) {
    DriverEntry e;
    d.require("driver", e.driver);
    d.check(!e.driver.empty(), "driver", "must name a driver");
    e.options = d.raw("options");
    e.line = d.node().Mark().line + 1;
    d.finish();
    out.push_back(std::move(e));
  }
  return out;
}

DaemonConfig parse(core::ConfigReader r) {
  DaemonConfig c;
  c.source_file = r.file();
  r.get("log_level", c.log_level);
  r.check(std::find(kLogLevels.begin(), kLogLevels.end(), c.log_level) != kLogLevels.end(), "log_level",
          fmt::format("must be one of {}", fmt::join(kLogLevels, ", ")));
  r.get("description", c.description);
  r.check(c.description.size() <= 4096, "description",
          "must be at most 4096 bytes (as set_description over the control socket)");
  // It goes out in every Status, whose readers refuse a string that is not UTF-8 (a Latin-1 file, say).
  r.check(core::is_valid_utf8(c.description), "description", "must be UTF-8 text");

  auto m = r.child("model");
  m.get("dir", c.model.dir);
  c.model.dir_line = m.line_of("dir");
  m.get("threads", c.model.threads);
  m.check(c.model.threads >= 1 && c.model.threads <= 64, "threads", "must be in [1, 64]");
  m.get("kind", c.model.kind);
  m.get("incremental", c.model.incremental);
  m.get("decoding", c.model.decoding);
  m.check(c.model.decoding == "argmax" || c.model.decoding == "expected", "decoding", "must be argmax or expected");
  m.check(c.model.kind == "capture" || c.model.kind == "kinematic", "kind", "must be capture or kinematic");
  m.finish();

  auto s = r.child("stream");
  s.get("model_rate_hz", c.stream.model_rate_hz);
  s.check(c.stream.model_rate_hz > 0 && c.stream.model_rate_hz <= 240, "model_rate_hz", "must be in (0, 240]");
  s.get("window_tokens", c.stream.window_tokens);
  s.check(c.stream.window_tokens >= 1 && c.stream.window_tokens <= 512, "window_tokens", "must be in [1, 512]");
  s.get("stale_after_s", c.stream.stale_after_s);
  s.check(c.stream.stale_after_s > 0, "stale_after_s", "must be > 0");
  s.get("ring_capacity", c.stream.ring_capacity);
  s.check(c.stream.ring_capacity >= 16 && c.stream.ring_capacity <= (1 << 20), "ring_capacity",
          "must be in [16, 1048576]");
  s.check(c.stream.stale_after_s <= 60, "stale_after_s", "must be <= 60");
  s.check(c.stream.model_rate_hz == static_cast<int>(c.stream.model_rate_hz), "model_rate_hz",
          "must be a whole number of frames per second (the resampler's grid is k / rate)");
  s.get("max_latency_s", c.stream.max_latency_s);
  s.check(c.stream.max_latency_s >= 0 && c.stream.max_latency_s <= 10, "max_latency_s", "must be in [0, 10]");
  s.get("max_backlog_frames", c.stream.max_backlog_frames);
  s.check(c.stream.max_backlog_frames >= 1 && c.stream.max_backlog_frames <= 65536, "max_backlog_frames",
          "must be in [1, 65536]");
  s.get("inference_queue", c.stream.inference_queue);
  s.check(c.stream.inference_queue >= 1 && c.stream.inference_queue <= 4096, "inference_queue", "must be in [1, 4096]");
  s.get("deterministic", c.stream.deterministic);
  {
    auto k = s.child("calibration");
    auto& cal = c.stream.calibration;
    k.get("pose", cal.pose);
    k.check(cal.pose == "tpose" || cal.pose == "npose", "pose", "must be tpose or npose");
    k.get("window_s", cal.window_s);
    k.check(cal.window_s > 0 && cal.window_s <= 60, "window_s", "must be in (0, 60]");
    k.get("acc_std_max_mps2", cal.acc_std_max_mps2);
    k.check(cal.acc_std_max_mps2 > 0, "acc_std_max_mps2", "must be > 0");
    k.get("gyro_max_radps", cal.gyro_max_radps);
    k.check(cal.gyro_max_radps > 0, "gyro_max_radps", "must be > 0");
    k.get("orientation_spread_max_rad", cal.orientation_spread_max_rad);
    k.check(cal.orientation_spread_max_rad > 0, "orientation_spread_max_rad", "must be > 0");
    k.get("required", cal.required);
    for (const auto& code : cal.required) {
      k.check(core::parse_imu_location(code).has_value(), "required",
              "unknown location '" + code + "' (H, LW, RW, LP, RP)");
    }
    k.get("timeout_s", cal.timeout_s);
    k.check(cal.timeout_s > 0 && cal.timeout_s <= 3600, "timeout_s", "must be in (0, 3600]");
    k.get("heading_sensor", cal.heading_sensor);
    k.check(core::parse_imu_location(cal.heading_sensor).has_value(), "heading_sensor", "must be H, LW, RW, LP or RP");
    k.get("device_world_up", cal.device_world_up);
    k.check(cal.device_world_up.empty() ||
                (cal.device_world_up.size() == 3 && std::isfinite(cal.device_world_up[0]) &&
                 std::isfinite(cal.device_world_up[1]) && std::isfinite(cal.device_world_up[2]) &&
                 cal.device_world_up[0] * cal.device_world_up[0] + cal.device_world_up[1] * cal.device_world_up[1] +
                         cal.device_world_up[2] * cal.device_world_up[2] >
                     1e-12),
            "device_world_up", "must be empty or a finite, non-zero [x, y, z]");
    k.get("snap_up_to_axis_deg", cal.snap_up_to_axis_deg);
    k.check(cal.snap_up_to_axis_deg >= 0 && cal.snap_up_to_axis_deg < 45, "snap_up_to_axis_deg", "must be in [0, 45)");
    k.get("remove_acc_bias", cal.remove_acc_bias);
    k.get("gravity_mps2", cal.gravity_mps2);
    k.check(cal.gravity_mps2 > 0 && cal.gravity_mps2 < 20, "gravity_mps2", "must be in (0, 20)");
    k.get("at_start", cal.at_start);
    k.finish();
  }
  s.finish();

  auto p = r.child("publish");
  p.get("pub_endpoint", c.publish.pub_endpoint);
  p.get("control_endpoint", c.publish.control_endpoint);
  if (const auto e = publish_endpoints_problem(c.publish)) p.fail(e->key, e->what);
  p.get("send_hwm", c.publish.send_hwm);
  p.check(c.publish.send_hwm >= 1 && c.publish.send_hwm <= (1 << 20), "send_hwm", "must be in [1, 1048576]");
  p.get("status_period_s", c.publish.status_period_s);
  p.check(c.publish.status_period_s >= 0.01 && c.publish.status_period_s <= 3600, "status_period_s",
          "must be in [0.01, 3600]");
  p.get("publish_imu", c.publish.publish_imu);
  p.get("num_joints", c.publish.num_joints);
  p.check(c.publish.num_joints == 22 || c.publish.num_joints == 24, "num_joints", "must be 22 or 24");
  p.get("queue_capacity", c.publish.queue_capacity);
  p.check(c.publish.queue_capacity >= 16 && c.publish.queue_capacity <= (1 << 20), "queue_capacity",
          "must be in [16, 1048576]");
  p.get("nodrop", c.publish.nodrop);
  p.get("linger_ms", c.publish.linger_ms);
  p.check(c.publish.linger_ms >= 0 && c.publish.linger_ms <= 10000, "linger_ms", "must be in [0, 10000]");
  p.get("wait_for_subscribers", c.publish.wait_for_subscribers);
  p.check(c.publish.wait_for_subscribers >= 0, "wait_for_subscribers", "must be >= 0");
  p.get("wait_timeout_s", c.publish.wait_timeout_s);
  p.check(c.publish.wait_timeout_s > 0 && c.publish.wait_timeout_s <= 86400, "wait_timeout_s", "must be in (0, 86400]");
  p.get("max_request_bytes", c.publish.max_request_bytes);
  p.check(c.publish.max_request_bytes >= 64 && c.publish.max_request_bytes <= (16 << 20), "max_request_bytes",
          "must be in [64, 16 MiB]");
  p.get("control_timeout_s", c.publish.control_timeout_s);
  p.check(c.publish.control_timeout_s > 0 && c.publish.control_timeout_s <= 3600, "control_timeout_s",
          "must be in (0, 3600]");
  p.finish();

  auto rec = r.child("record");
  rec.get("path", c.record.path);
  rec.get("dir", c.record.dir);
  for (const auto& [key, value] : {std::pair{"path", &c.record.path}, std::pair{"dir", &c.record.dir}}) {
    rec.check(core::is_valid_utf8(*value) && value->find('\0') == std::string::npos, key,
              "must be UTF-8 text without NUL bytes (it is a file name, shown in Status.recording)");
  }
  rec.get("queue_capacity", c.record.queue_capacity);
  rec.check(c.record.queue_capacity >= 16 && c.record.queue_capacity <= (1 << 22), "queue_capacity",
            "must be in [16, 4194304]");
  rec.get("flush_interval_s", c.record.flush_interval_s);
  rec.check(c.record.flush_interval_s > 0 && c.record.flush_interval_s <= 3600, "flush_interval_s",
            "must be in (0, 3600]");
  rec.get("flush_records", c.record.flush_records);
  rec.check(c.record.flush_records >= 1, "flush_records", "must be >= 1");
  rec.get("sync", c.record.sync);
  rec.finish();

  c.imu = read_drivers(r, "imu");
  c.camera = read_drivers(r, "camera");
  r.finish();
  return c;
}

}  // namespace

DaemonConfig load_daemon_config(const std::string& path) {
  DaemonConfig c = parse(core::ConfigReader::load_file(path));
  std::ifstream in(path, std::ios::binary);  // the text goes into recordings (docs/RECORDING.md record 3)
  std::ostringstream text;
  text << in.rdbuf();
  c.yaml_text = text.str();
  return c;
}

DaemonConfig parse_daemon_config(const std::string& yaml_text, const std::string& name) {
  DaemonConfig c = parse(core::ConfigReader::from_string(yaml_text, name));
  c.yaml_text = yaml_text;
  return c;
}

}  // namespace ego4o::daemon
