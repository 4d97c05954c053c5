// A live daemon in process: sim wearer in real time -> poses at 30/s with gapless seq, status, events, a sensor lost
// and back, control.
#include <catch2/catch.hpp>

#include <iostream>

#include "tests/test_daemon_support.h"

using namespace ego4o;
using test::DaemonThread;
using test::Subscriber;

namespace {

// One sim wearer (in real time unless `speed` says otherwise), status twice a second; `sim_options` are extra
// lines of the sim's options block.
std::string live_yaml(const std::string& sim_options, const std::string& speed = "1") {
  return test::daemon_yaml(
      "  status_period_s: 0.5\n"
      "  wait_for_subscribers: 1\n"
      "  wait_timeout_s: 5\n",
      "stream:\n"
      "  stale_after_s: 0.3\n"
      "  calibration:\n"
      "    window_s: 1.0\n"
      "imu:\n"
      "  - driver: sim\n"
      "    options:\n"
      "      rate_hz: 60\n"
      "      speed: " +
          speed + "\n" + sim_options);
}

// Runs a daemon on `yaml` for `for_s` (or until its sources finish) with one subscriber; returns its statuses.
std::vector<v1::Status> run_statuses(const std::string& yaml, std::optional<double> for_s) {
  zmq::context_t ctx(1);
  DaemonThread d(DaemonThread::options(yaml), for_s);
  Subscriber sub(ctx, d.pub());
  REQUIRE(d.wait_done(10.0));
  CHECK(d.result().exit_code == 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  sub.stop();
  return sub.decoded<v1::Status>("status");
}

bool has_event(const std::vector<v1::Event>& ev, v1::EventKind k, v1::ImuLocation loc = v1::IMU_LOCATION_UNSPECIFIED) {
  for (const auto& e : ev) {
    if (e.kind() == k && (loc == v1::IMU_LOCATION_UNSPECIFIED || e.location() == loc)) return true;
  }
  return false;
}

}  // namespace

TEST_CASE("a live daemon publishes poses at the model rate, survives a lost sensor and obeys control",
          "[daemon][integration]") {
  zmq::context_t ctx(1);
  const double run_s = 5.0;
  DaemonThread d(DaemonThread::options(live_yaml("      disconnect:\n"
                                                 "        - {location: LW, at_s: 2.0, for_s: 1.0}\n")),
                 run_s);
  Subscriber sub(ctx, d.pub());
  test::ControlClient ctl(ctx, d.ctl());

  // Control while running: a status poll, a description.
  auto rep = ctl.request(test::status_request(41));
  REQUIRE(rep);
  CHECK(rep->ok());
  CHECK(rep->id() == 41);
  CHECK(rep->status().protocol_version() == 1);
  v1::Request desc;
  desc.set_id(42);
  desc.mutable_set_description()->set_text("a person walks");
  rep = ctl.request(desc);
  REQUIRE(rep);
  CHECK(rep->ok());
  CHECK(rep->status().description() == "a person walks");

  // The sim's LW disconnects at 2.0 s for 1.0 s: wait for it to come back, then drop RP by command.
  auto lw_back = [](const std::vector<test::Received>& msgs) {
    bool lost = false;
    for (const auto& m : msgs) {
      if (m.topic != "event") continue;
      v1::Event e;
      e.ParseFromString(m.payload);
      if (e.kind() == v1::EVENT_KIND_SENSOR_LOST && e.location() == v1::IMU_LOCATION_LW) lost = true;
      if (lost && e.kind() == v1::EVENT_KIND_SENSOR_CONNECTED && e.location() == v1::IMU_LOCATION_LW) return true;
    }
    return false;
  };
  REQUIRE(sub.wait_for(lw_back, 4.5));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  v1::Request mask;
  mask.set_id(43);
  mask.mutable_set_active_sensors()->set_mask(0b01111);  // without RP
  rep = ctl.request(mask);
  REQUIRE(rep);
  CHECK(rep->ok());
  CHECK(rep->status().enabled_sensors() == 0b01111);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  mask.mutable_set_active_sensors()->set_mask(0b11111);
  REQUIRE(ctl.request(mask));

  REQUIRE(d.wait_done(run_s + 5.0));
  CHECK(d.result().exit_code == 0);
  CHECK_THAT(d.result().reason, Catch::Contains("for-s"));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  sub.stop();

  const auto poses = sub.decoded<v1::Pose>("pose");
  const auto events = sub.decoded<v1::Event>("event");
  const auto statuses = sub.decoded<v1::Status>("status");

  // Poses: 30 per second of stream time (the run is 5 s), sequence numbers and frames without gaps.
  REQUIRE(poses.size() >= 2);
  CHECK(poses.size() >= 140);
  CHECK(poses.size() <= 152);
  for (size_t i = 0; i < poses.size(); ++i) {
    INFO("pose " << i);
    CHECK(poses[i].seq() == i);
    if (i > 0) CHECK(poses[i].frame_index() == poses[i - 1].frame_index() + 1);
    CHECK(poses[i].num_joints() == 22);
    CHECK(poses[i].local_quat_wxyz_size() == 88);
    CHECK(poses[i].joint_positions_m_size() == 66);
    // The sim's noise model puts a stamp error of ~1 ms std (clamped to 0.45 periods) on host
    // stamps, so the newest sample may lie a few ms after its publication.
    CHECK(poses[i].publish_t_ns() >= poses[i].t_ns() - 8'000'000);
    CHECK(poses[i].t_ns() >= poses[i].frame_t_ns());  // the newest sample is at or after the frame
  }
  // Arrival rate over the run (counts, not latency): 30/s within 15 %.
  const auto msgs = sub.messages();
  std::vector<std::chrono::steady_clock::time_point> at;
  for (const auto& m : msgs) {
    if (m.topic == "pose") at.push_back(m.at);
  }
  const double span_s = std::chrono::duration<double>(at.back() - at.front()).count();
  const double rate = (at.size() - 1) / span_s;
  std::cout << "live: " << poses.size() << " poses over " << span_s << " s = " << rate << " /s\n";
  CHECK(rate == Approx(30.0).epsilon(0.15));

  // The active mask: calibrated (all five), LW dropped and back, RP dropped by command and back.
  std::vector<uint32_t> runs;
  for (const auto& p : poses) {
    if (runs.empty() || runs.back() != p.active_sensors()) runs.push_back(p.active_sensors());
  }
  std::string seen;
  for (auto m : runs) seen += fmt::format("{:#x} ", m);
  INFO("active mask runs: " << seen);
  auto find_from = [&](size_t from, uint32_t m) {
    for (size_t i = from; i < runs.size(); ++i) {
      if (runs[i] == m) return i;
    }
    return runs.size();
  };
  const size_t a = find_from(0, 0x1f);
  const size_t b = find_from(a, 0x1d);  // LW lost
  const size_t c = find_from(b, 0x1f);  // LW back
  const size_t e = find_from(c, 0x0f);  // RP disabled
  const size_t f = find_from(e, 0x1f);  // RP enabled again
  CHECK(runs.front() == 0);             // before calibration nothing is active
  CHECK(a < runs.size());
  CHECK(b < runs.size());
  CHECK(c < runs.size());
  CHECK(e < runs.size());
  CHECK(f < runs.size());

  // Events, numbered without gaps.
  for (size_t i = 0; i < events.size(); ++i) CHECK(events[i].seq() == i);
  CHECK(has_event(events, v1::EVENT_KIND_CALIBRATION_STARTED));
  CHECK(has_event(events, v1::EVENT_KIND_CALIBRATION_DONE));
  CHECK(has_event(events, v1::EVENT_KIND_SENSOR_LOST, v1::IMU_LOCATION_LW));
  CHECK(has_event(events, v1::EVENT_KIND_SENSOR_CONNECTED, v1::IMU_LOCATION_LW));
  CHECK(has_event(events, v1::EVENT_KIND_DESCRIPTION_CHANGED));
  CHECK(has_event(events, v1::EVENT_KIND_ACTIVE_SENSORS_CHANGED));
  CHECK_FALSE(has_event(events, v1::EVENT_KIND_SENSOR_LOST, v1::IMU_LOCATION_H));
  REQUIRE_FALSE(events.empty());
  CHECK(events.back().kind() == v1::EVENT_KIND_SHUTDOWN);

  // Status every 0.5 s with per-sensor rates, latency percentiles and counters.
  CHECK(statuses.size() >= 8);
  for (size_t i = 0; i < statuses.size(); ++i) CHECK(statuses[i].seq() == i);
  REQUIRE(statuses.size() >= 4);
  const auto& mid = statuses[statuses.size() / 2];
  CHECK(mid.sensors_size() == 5);
  for (const auto& s : mid.sensors()) {
    INFO(v1::ImuLocation_Name(s.location()));
    CHECK(s.driver() == "sim");
    if (s.location() != v1::IMU_LOCATION_LW) CHECK(s.rate_hz() == Approx(60.0f).epsilon(0.2));
    CHECK(s.ring_drops() == 0);
  }
  CHECK(mid.calibration() == v1::CALIBRATION_STATE_CALIBRATED);
  CHECK(mid.frame_rate_hz() == 30.0f);
  CHECK(mid.latency().count() > 0);
  CHECK(mid.latency().p50_ms() > -8.0f);  // stamp noise, see above
  CHECK(mid.latency().p99_ms() >= mid.latency().p50_ms());
  CHECK(mid.latency().p99_ms() < 500.0f);
  CHECK(mid.model_latency().count() > 0);
  CHECK(test::error_count(mid, "publish_drop") == 0);
  CHECK(test::error_count(mid, "control_parse_error") == 0);
  CHECK(test::error_count(statuses.back(), "resampler_silence_frames") == 0);  // one sensor lost, never all
  std::cout << "live: latency newest sample -> publish p50 " << mid.latency().p50_ms() << " ms, p99 "
            << mid.latency().p99_ms() << " ms; model p50 " << mid.model_latency().p50_ms() << " ms\n";
  const auto& last = statuses.back();
  CHECK(last.poses_published() == poses.size());
  CHECK(last.description() == "a person walks");
}

TEST_CASE("frames emitted while every sensor is silent are counted in the status", "[daemon][integration]") {
  const auto statuses = run_statuses(live_yaml("      locations: [H]\n"
                                               "      disconnect:\n"
                                               "        - {location: H, at_s: 1.5, for_s: 1.0}\n"),
                                     3.5);
  REQUIRE_FALSE(statuses.empty());
  // The only sensor is silent for 1.0 s; after stale_after_s + max_latency_s (0.4 s) the wall clock drives the
  // frame grid: about 18 frames, all counted. A replay would not have them (docs/DAEMON.md).
  const uint64_t silent = test::error_count(statuses.back(), "resampler_silence_frames");
  CHECK(silent >= 5);
  CHECK(silent <= 40);
}

TEST_CASE("a sim paced faster than real time reports no latency and ages its sensors on the data's clock",
          "[daemon][integration]") {
  // At speed 4 the stamps run ahead of the wall clock (4 s of motion a second), so publish_t_ns - t_ns would be a
  // negative "latency" and every sensor's age negative.
  const auto statuses = run_statuses(live_yaml("      duration_s: 6\n", "4"), std::nullopt);
  REQUIRE(statuses.size() >= 2);
  CHECK(statuses.back().poses_published() > 100);  // 6 s of motion at 30 poses/s, in about 1.5 s
  for (const auto& st : statuses) {
    CHECK(st.latency().count() == 0);
    CHECK(st.model_latency().count() > 0);
    for (const auto& s : st.sensors()) {
      INFO(v1::ImuLocation_Name(s.location()));
      CHECK(s.last_sample_age_ms() >= 0.0f);
      CHECK(s.last_sample_age_ms() < 1000.0f);
    }
  }
}
