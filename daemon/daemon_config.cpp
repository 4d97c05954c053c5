// Loading and validating the daemon configuration.
#include "daemon/daemon_config.h"

#include "pipeline/core/config.h"

namespace ego4o::daemon {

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
  static const std::vector<std::string> levels = {"trace", "debug", "info", "warn", "error", "off"};
  r.check(std::find(levels.begin(), levels.end(), c.log_level) != levels.end(), "log_level",
          "must be one of trace, debug, info, warn, error, off");
  r.get("description", c.description);

  auto m = r.child("model");
  m.get("dir", c.model.dir);
  m.get("threads", c.model.threads);
  m.check(c.model.threads >= 1 && c.model.threads <= 64, "threads", "must be in [1, 64]");
  m.finish();

  auto s = r.child("stream");
  s.get("model_rate_hz", c.stream.model_rate_hz);
  s.check(c.stream.model_rate_hz > 0 && c.stream.model_rate_hz <= 240, "model_rate_hz", "must be in (0, 240]");
  s.get("window_tokens", c.stream.window_tokens);
  s.check(c.stream.window_tokens >= 1 && c.stream.window_tokens <= 512, "window_tokens", "must be in [1, 512]");
  s.get("stale_after_s", c.stream.stale_after_s);
  s.check(c.stream.stale_after_s > 0, "stale_after_s", "must be > 0");
  s.get("ring_capacity", c.stream.ring_capacity);
  s.check(c.stream.ring_capacity >= 16, "ring_capacity", "must be >= 16");
  s.finish();

  auto p = r.child("publish");
  p.get("pub_endpoint", c.publish.pub_endpoint);
  p.check(!c.publish.pub_endpoint.empty(), "pub_endpoint", "must not be empty");
  p.get("control_endpoint", c.publish.control_endpoint);
  p.check(!c.publish.control_endpoint.empty(), "control_endpoint", "must not be empty");
  p.get("send_hwm", c.publish.send_hwm);
  p.check(c.publish.send_hwm >= 1, "send_hwm", "must be >= 1");
  p.get("status_period_s", c.publish.status_period_s);
  p.check(c.publish.status_period_s > 0, "status_period_s", "must be > 0");
  p.get("publish_imu", c.publish.publish_imu);
  p.finish();

  c.imu = read_drivers(r, "imu");
  c.camera = read_drivers(r, "camera");
  r.finish();
  return c;
}

}  // namespace

DaemonConfig load_daemon_config(const std::string& path) { return parse(core::ConfigReader::load_file(path)); }

DaemonConfig parse_daemon_config(const std::string& yaml_text, const std::string& name) {
  return parse(core::ConfigReader::from_string(yaml_text, name));
}

}  // namespace ego4o::daemon
