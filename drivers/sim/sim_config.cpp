// Loading and validating the `sim` and `sim-camera` options blocks (errors name file:line:key).
#include <cmath>
#include <set>
#include <stdexcept>

#include "drivers/sim/sim.h"
#include "pipeline/core/config.h"

namespace ego4o::drivers::sim {

namespace {

constexpr int kMaxPoolMiB = 1024;  // 64 buffers of 1080p RGB are 380 MiB

core::ImuLocation read_location(core::ConfigReader& r, const std::string& key) {
  std::string code;
  r.require(key, code);
  const auto loc = core::parse_imu_location(code);
  if (!loc) r.fail(key, "must be one of H, LW, RW, LP, RP (got '" + code + "')");
  return *loc;
}

// Turns a validate() message "SimConfig.field ..." into an error at that key.
template <typename Config>
void validate_at(const Config& c, core::ConfigReader& r, const char* type_name) {
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    std::string msg = e.what();
    const std::string prefix = std::string(type_name) + ".";
    std::string key = "<options>";
    if (msg.rfind(prefix, 0) == 0) {
      const auto space = msg.find(' ');
      key = msg.substr(prefix.size(), space - prefix.size());
      msg = msg.substr(space + 1);
    }
    r.fail(key, msg);
  }
}

}  // namespace

void SimConfig::validate() const {
  auto bad = [](const std::string& field, const std::string& what) {
    throw std::invalid_argument("SimConfig." + field + " " + what);
  };
  if (locations.empty()) bad("locations", "must name at least one of H, LW, RW, LP, RP");
  std::set<core::ImuLocation> seen(locations.begin(), locations.end());
  if (seen.size() != locations.size()) bad("locations", "must not repeat a location");
  if (!(rate_hz >= 1.0 && rate_hz <= 2000.0)) bad("rate_hz", "must be in [1, 2000]");
  if (motion.empty()) bad("motion", "must be builtin:<name> or a mocap file path");
  if (!(motion_fps == 0 || (motion_fps >= 1 && motion_fps <= 1000)))
    bad("motion_fps", "must be 0 (the file's own rate) or in [1, 1000]");
  if (!(timestamp_jitter_ms >= 0)) bad("timestamp_jitter_ms", "must be >= 0");
  if (!(speed >= 0) || !std::isfinite(speed)) bad("speed", "must be >= 0 (0 = as fast as possible)");
  if (!(duration_s >= 0 && duration_s <= 1e7)) bad("duration_s", "must be in [0, 1e7] (0 = forever / one pass)");
  if (!(device_tick_hz > 0)) bad("device_tick_hz", "must be > 0");
  if (device_tick_bits < 2 || device_tick_bits > 62) bad("device_tick_bits", "must be in [2, 62]");
  if (device_tick_bits < 62 && device_tick_start >= (uint64_t{1} << device_tick_bits)) {
    bad("device_tick_start", "must be below 2^device_tick_bits");
  }
  if (!(gyro_noise_radps >= 0)) bad("gyro_noise_radps", "must be >= 0");
  if (!std::isfinite(world_yaw_deg)) bad("world_yaw_deg", "must be finite");
  for (const auto& d : disconnects) {
    if (!(d.at_s >= 0) || !(d.for_s > 0)) bad("disconnect", "entries need at_s >= 0 and for_s > 0");
  }
  for (const auto& d : dropouts) {
    if (!(d.at_s >= 0) || d.samples < 1) bad("dropouts", "entries need at_s >= 0 and samples >= 1");
  }
  try {
    noise.validate();
  } catch (const std::invalid_argument& e) {
    bad("noise", std::string("is invalid: ") + e.what());
  }
}

SimConfig load_sim_config(const DriverOptions& opt) {
  core::ConfigReader r = options_reader(opt);
  SimConfig c;
  if (r.has("locations")) {
    const YAML::Node n = r.raw("locations");
    if (!n.IsSequence()) r.fail("locations", "must be a list such as [H, LW, RW, LP, RP]");
    c.locations.clear();
    for (const auto& item : n) {
      std::string code;
      try {
        code = item.as<std::string>();
      } catch (const YAML::Exception&) {
        r.fail("locations", "must list location codes");
      }
      const auto loc = core::parse_imu_location(code);
      if (!loc) r.fail("locations", "has '" + code + "'; known: H, LW, RW, LP, RP");
      c.locations.push_back(*loc);
    }
  }
  r.get("rate_hz", c.rate_hz);
  r.get("motion", c.motion);
  r.get("motion_fps", c.motion_fps);
  r.get("loop", c.loop);
  if (r.has("noise")) {
    const YAML::Node n = r.raw("noise");
    if (n.IsMap()) {
      core::ConfigReader nr = r.child("noise");
      c.noise = imu::load_noise_config(nr);  // NoiseConfig keys; `enabled` defaults to true; finish()es
    } else {
      bool on = true;
      r.get("noise", on);
      c.noise = on ? imu::NoiseConfig{} : imu::NoiseConfig::off();
    }
  }
  r.get("seed", c.seed);
  r.get("timestamp_jitter_ms", c.timestamp_jitter_ms);
  for (auto& d : r.sequence("dropouts")) {
    SimDropout x;
    x.location = read_location(d, "location");
    d.require("at_s", x.at_s);
    d.get("samples", x.samples);
    d.check(x.at_s >= 0, "at_s", "must be >= 0");
    d.check(x.samples >= 1, "samples", "must be >= 1");
    d.finish();
    c.dropouts.push_back(x);
  }
  for (auto& d : r.sequence("disconnect")) {
    SimDisconnect x;
    x.location = read_location(d, "location");
    d.require("at_s", x.at_s);
    d.require("for_s", x.for_s);
    d.check(x.at_s >= 0, "at_s", "must be >= 0");
    d.check(x.for_s > 0, "for_s", "must be > 0");
    d.finish();
    c.disconnects.push_back(x);
  }
  r.get("speed", c.speed);
  r.get("duration_s", c.duration_s);
  if (r.has("acc")) {
    std::string a;
    r.get("acc", a);
    if (a == "specific_force") {
      c.acc = AccOutput::kSpecificForce;
    } else if (a == "free") {
      c.acc = AccOutput::kFreeAcceleration;
    } else {
      r.fail("acc", "must be specific_force or free (got '" + a + "')");
    }
  }
  r.get("world_yaw_deg", c.world_yaw_deg);
  r.get("gyro", c.gyro);
  r.get("gyro_noise_radps", c.gyro_noise_radps);
  r.get("device_tick_hz", c.device_tick_hz);
  r.get("device_tick_bits", c.device_tick_bits);
  r.get("device_tick_start", c.device_tick_start);
  r.get("sensor_id_base", c.sensor_id_base);
  r.finish();
  validate_at(c, r, "SimConfig");
  return c;
}

void SimCameraConfig::validate() const {
  auto bad = [](const std::string& field, const std::string& what) {
    throw std::invalid_argument("SimCameraConfig." + field + " " + what);
  };
  if (!(rate_hz > 0 && rate_hz <= 1000)) bad("rate_hz", "must be in (0, 1000]");
  if (width < 1 || width > 8192) bad("width", "must be in [1, 8192]");
  if (height < 1 || height > 8192) bad("height", "must be in [1, 8192]");
  if (format != stream::PixelFormat::kGray8 && format != stream::PixelFormat::kRgb8)
    bad("format", "must be gray8 or rgb8");
  if (pool_buffers < 1 || pool_buffers > 256) bad("pool_buffers", "must be in [1, 256]");
  // The pool is allocated and filled up front: each key in range can still multiply to tens of GB.
  const double pool_mib =
      double(width) * height * (format == stream::PixelFormat::kRgb8 ? 3 : 1) * pool_buffers / double(1 << 20);
  if (pool_mib > kMaxPoolMiB) {
    bad("pool_buffers", "times width x height x bytes per pixel is " + std::to_string(std::lround(pool_mib)) +
                            " MiB of frame buffers, more than the " + std::to_string(kMaxPoolMiB) +
                            " MiB a simulated camera may hold");
  }
  if (!(speed >= 0) || !std::isfinite(speed)) bad("speed", "must be >= 0 (0 = as fast as possible)");
  if (!(duration_s >= 0 && duration_s <= 1e7)) bad("duration_s", "must be in [0, 1e7] (0 = forever)");
}

SimCameraConfig load_sim_camera_config(const DriverOptions& opt) {
  core::ConfigReader r = options_reader(opt);
  SimCameraConfig c;
  r.get("camera_id", c.camera_id);
  r.get("rate_hz", c.rate_hz);
  r.get("width", c.width);
  r.get("height", c.height);
  if (r.has("format")) {
    std::string f;
    r.get("format", f);
    if (f == "gray8") {
      c.format = stream::PixelFormat::kGray8;
    } else if (f == "rgb8") {
      c.format = stream::PixelFormat::kRgb8;
    } else {
      r.fail("format", "must be gray8 or rgb8 (got '" + f + "')");
    }
  }
  if (r.has("pattern")) {
    std::string p;
    r.get("pattern", p);
    if (p == "blank") {
      c.pattern = CameraPattern::kBlank;
    } else if (p == "bars") {
      c.pattern = CameraPattern::kBars;
    } else if (p == "moving") {
      c.pattern = CameraPattern::kMoving;
    } else {
      r.fail("pattern", "must be blank, bars or moving (got '" + p + "')");
    }
  }
  r.get("pool_buffers", c.pool_buffers);
  r.get("speed", c.speed);
  r.get("duration_s", c.duration_s);
  r.finish();
  validate_at(c, r, "SimCameraConfig");
  return c;
}

}  // namespace ego4o::drivers::sim
