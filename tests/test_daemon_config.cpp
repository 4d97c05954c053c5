// The daemon config's runtime keys: defaults, the shipped files, mapping onto the stream stages, errors naming
// file:line:key.
#include <catch2/catch.hpp>

#include <filesystem>

#include "daemon/daemon_config.h"
#include "daemon/runtime/config_map.h"
#include "pipeline/core/config.h"
#include "pipeline/core/skeleton.h"

using namespace ego4o;

TEST_CASE("configs/default.yaml spells out the defaults of every runtime key", "[daemon][config]") {
  const auto f = daemon::load_daemon_config(std::string(EGO4O_SOURCE_DIR) + "/configs/default.yaml");
  const auto d = daemon::parse_daemon_config("{}");
  // The one deliberate difference: the shipped config streams with the shipped model (models/default), an
  // empty config with the model-free estimator (the runtime library alone knows only that one).
  CHECK(f.model.kind == "capture");
  CHECK(d.model.kind == "kinematic");
  CHECK(f.model.dir == d.model.dir);
  CHECK(f.model.incremental == d.model.incremental);
  CHECK(f.model.decoding == d.model.decoding);
  CHECK(f.stream.max_latency_s == d.stream.max_latency_s);
  CHECK(f.stream.max_backlog_frames == d.stream.max_backlog_frames);
  CHECK(f.stream.inference_queue == d.stream.inference_queue);
  CHECK(f.stream.deterministic == d.stream.deterministic);
  CHECK(f.stream.calibration.pose == d.stream.calibration.pose);
  CHECK(f.stream.calibration.window_s == d.stream.calibration.window_s);
  CHECK(f.stream.calibration.acc_std_max_mps2 == d.stream.calibration.acc_std_max_mps2);
  CHECK(f.stream.calibration.gyro_max_radps == d.stream.calibration.gyro_max_radps);
  CHECK(f.stream.calibration.orientation_spread_max_rad == d.stream.calibration.orientation_spread_max_rad);
  CHECK(f.stream.calibration.required == d.stream.calibration.required);
  CHECK(f.stream.calibration.timeout_s == d.stream.calibration.timeout_s);
  CHECK(f.stream.calibration.heading_sensor == d.stream.calibration.heading_sensor);
  CHECK(f.stream.calibration.device_world_up == d.stream.calibration.device_world_up);
  CHECK(f.stream.calibration.snap_up_to_axis_deg == d.stream.calibration.snap_up_to_axis_deg);
  CHECK(f.stream.calibration.remove_acc_bias == d.stream.calibration.remove_acc_bias);
  CHECK(f.stream.calibration.gravity_mps2 == d.stream.calibration.gravity_mps2);
  CHECK(f.stream.calibration.at_start == d.stream.calibration.at_start);
  CHECK(f.publish.num_joints == d.publish.num_joints);
  CHECK(f.publish.queue_capacity == d.publish.queue_capacity);
  CHECK(f.publish.nodrop == d.publish.nodrop);
  CHECK(f.publish.linger_ms == d.publish.linger_ms);
  CHECK(f.publish.wait_for_subscribers == d.publish.wait_for_subscribers);
  CHECK(f.publish.wait_timeout_s == d.publish.wait_timeout_s);
  CHECK(f.publish.max_request_bytes == d.publish.max_request_bytes);
  CHECK(f.publish.control_timeout_s == d.publish.control_timeout_s);
  CHECK(f.record.path == d.record.path);
  CHECK(f.record.dir == d.record.dir);
  CHECK(f.record.queue_capacity == d.record.queue_capacity);
  CHECK(f.record.flush_interval_s == d.record.flush_interval_s);
  CHECK(f.record.flush_records == d.record.flush_records);
  CHECK(f.record.sync == d.record.sync);
  CHECK_FALSE(f.yaml_text.empty());
}

TEST_CASE("every configs/test-*.yaml loads", "[daemon][config]") {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::string(EGO4O_SOURCE_DIR) + "/configs")) {
    const auto name = e.path().filename().string();
    if (name.rfind("test-", 0) != 0 || e.path().extension() != ".yaml") continue;
    INFO(name);
    const auto c = daemon::load_daemon_config(e.path().string());
    CHECK(c.model.kind == "kinematic");
    ++n;
  }
  CHECK(n >= 2);
}

TEST_CASE("the stream section maps onto the resampler, calibration and tokenizer", "[daemon][config]") {
  const auto c = daemon::parse_daemon_config(
      "stream:\n"
      "  model_rate_hz: 30\n"
      "  stale_after_s: 0.3\n"
      "  max_latency_s: 0.05\n"
      "  max_backlog_frames: 45\n"
      "  window_tokens: 8\n"
      "  calibration:\n"
      "    pose: npose\n"
      "    window_s: 1.5\n"
      "    required: [H, LW]\n"
      "    heading_sensor: LP\n"
      "    device_world_up: [0, 0, 2]\n"
      "    timeout_s: 12\n");
  const auto r = runtime::resampler_config(c);
  CHECK(r.frame_rate_hz == 30);
  CHECK(r.stale_after_s == 0.3);
  CHECK(r.max_latency_s == 0.05);
  CHECK(r.max_backlog_frames == 45);
  const auto k = runtime::calibration_config(c);
  CHECK(k.stillness.window_s == 1.5);
  CHECK(k.stillness.required_mask == 0b00011);
  CHECK(k.heading_sensor == core::ImuLocation::LP);
  REQUIRE(k.device_world_up);
  CHECK(k.device_world_up->isApprox(core::Vec3::UnitZ()));
  CHECK(k.timeout_s == 12);
  // N-pose: the forearms point down, the head and thighs are as in the T-pose.
  const core::Vec3 lw_axis = k.R_world_bone_pose[core::index_of(core::ImuLocation::LW)] * core::Vec3::UnitX();
  CHECK(lw_axis.isApprox(-core::Vec3::UnitY(), 1e-9));
  CHECK(k.R_world_bone_pose[core::index_of(core::ImuLocation::H)].isIdentity(1e-12));
  const auto s = runtime::estimator_spec(c);
  CHECK(s.kind == "kinematic");  // the default of a config that names no model kind
  CHECK(s.frame_rate_hz == 30);
  CHECK(s.window_tokens == 8);
}

TEST_CASE("runtime keys are validated with file, line and key", "[daemon][config]") {
  auto err = [](const std::string& text) {
    try {
      daemon::parse_daemon_config(text, "t.yaml");
    } catch (const core::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK_THAT(err("model:\n  kind: magic\n"), Catch::Contains("t.yaml:2") && Catch::Contains("model.kind"));
  CHECK_THAT(err("stream:\n  model_rate_hz: 29.5\n"), Catch::Contains("stream.model_rate_hz"));
  CHECK_THAT(err("stream:\n  calibration:\n    pose: apose\n"),
             Catch::Contains("t.yaml:3") && Catch::Contains("stream.calibration.pose"));
  CHECK_THAT(err("stream:\n  calibration:\n    required: [H, XX]\n"), Catch::Contains("stream.calibration.required"));
  CHECK_THAT(err("stream:\n  calibration:\n    device_world_up: [0, 1]\n"), Catch::Contains("device_world_up"));
  CHECK_THAT(err("stream:\n  calibration:\n    device_world_up: [.inf, 0, 0]\n"),
             Catch::Contains("t.yaml:3") && Catch::Contains("stream.calibration.device_world_up"));
  CHECK_THAT(err("stream:\n  calibration:\n    windw_s: 2\n"), Catch::Contains("stream.calibration.windw_s"));
  CHECK_THAT(err("stream:\n  inference_queue: 0\n"), Catch::Contains("stream.inference_queue"));
  CHECK_THAT(err("publish:\n  num_joints: 23\n"), Catch::Contains("publish.num_joints"));
  CHECK_THAT(err("publish:\n  max_request_bytes: 10\n"), Catch::Contains("publish.max_request_bytes"));
  CHECK_THAT(err("record:\n  flush_records: 0\n"),
             Catch::Contains("t.yaml:2") && Catch::Contains("record.flush_records"));
  CHECK_THAT(err("record:\n  flush_interval: 1\n"), Catch::Contains("record.flush_interval"));
  // Finite upper bounds: past them the ns arithmetic overflows or the queue allocation fails unnamed.
  CHECK_THAT(err("publish:\n  control_timeout_s: 1.0e10\n"), Catch::Contains("publish.control_timeout_s"));
  CHECK_THAT(err("publish:\n  status_period_s: 1.0e-10\n"), Catch::Contains("publish.status_period_s"));
  CHECK_THAT(err("publish:\n  status_period_s: .inf\n"), Catch::Contains("publish.status_period_s"));
  CHECK_THAT(err("stream:\n  ring_capacity: 2000000\n"), Catch::Contains("stream.ring_capacity"));
  CHECK_THAT(err("record:\n  flush_interval_s: .nan\n"), Catch::Contains("record.flush_interval_s"));
  CHECK_THAT(err("description: " + std::string(5000, 'a') + "\n"),
             Catch::Contains("t.yaml:1") && Catch::Contains("description"));
  // Text that goes out in Status must be UTF-8 (a Latin-1 config file), and a file name must not hold a NUL.
  CHECK_THAT(err("description: caf\xe9 au lait\n"),
             Catch::Contains("t.yaml:1") && Catch::Contains("description") && Catch::Contains("UTF-8"));
  CHECK(err("description: caf\xc3\xa9 au lait\n") == "no error");
  CHECK_THAT(err("record:\n  dir: /data/caf\xe9\n"), Catch::Contains("t.yaml:2") && Catch::Contains("record.dir"));
  CHECK_THAT(err("record:\n  path: \"/tmp/a\\0b.e4rec\"\n"), Catch::Contains("record.path") && Catch::Contains("NUL"));
  CHECK_THAT(err("log_level: INFO\n"), Catch::Contains("t.yaml:1") && Catch::Contains("log_level") &&
                                           Catch::Contains("must be one of trace, debug, info, warn, error, off"));
  CHECK(err("publish:\n  nodrop: true\n  wait_for_subscribers: 2\n") == "no error");
  // Endpoints ZeroMQ would bind without a word but not as written: a wrapped tcp port, one ipc path twice.
  CHECK_THAT(err("publish:\n  pub_endpoint: tcp://127.0.0.1:99999\n"),
             Catch::Contains("t.yaml:2") && Catch::Contains("publish.pub_endpoint") && Catch::Contains("1-65535"));
  CHECK_THAT(err("publish:\n  control_endpoint: tcp://127.0.0.1:-1\n"), Catch::Contains("publish.control_endpoint"));
  CHECK_THAT(err("publish:\n  pub_endpoint: tcp://127.0.0.1\n"), Catch::Contains("has no port"));
  CHECK_THAT(err("publish:\n  pub_endpoint: tcp://127.0.0.1:x\n"), Catch::Contains("publish.pub_endpoint"));
  CHECK_THAT(err("publish:\n  pub_endpoint: ipc:///tmp/e\n  control_endpoint: ipc:///tmp/e\n"),
             Catch::Contains("t.yaml:3") && Catch::Contains("publish.control_endpoint") &&
                 Catch::Contains("the same as pub_endpoint"));
  CHECK(err("publish:\n  pub_endpoint: tcp://127.0.0.1:0\n  control_endpoint: tcp://127.0.0.1:0\n") == "no error");
  CHECK(err("publish:\n  pub_endpoint: tcp://*:5555\n  control_endpoint: tcp://[::1]:*\n") == "no error");
  CHECK(daemon::endpoint_problem("ipc:///tmp/x").empty());
  CHECK(!daemon::endpoint_problem("").empty());
}

TEST_CASE("location codes and masks", "[daemon][config]") {
  CHECK(runtime::mask_of_codes({"H", "RP"}) == 0b10001);
  CHECK(runtime::codes_of_mask(0b10001) == "H,RP");
  CHECK(runtime::codes_of_mask(0).empty());
  CHECK_THROWS(runtime::mask_of_codes({"LEFT"}));
}
