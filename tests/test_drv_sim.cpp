// The simulated wearer: rate, locations, sequences, dropouts, disconnects, T-pose gravity, determinism, config errors.
#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <mutex>
#include <set>
#include <thread>

#include "drivers/sim/motion_source.h"
#include "drivers/sim/sim.h"
#include "pipeline/core/clock.h"
#include "pipeline/core/config.h"
#include "pipeline/core/skeleton.h"
#include "pipeline/imu/specific_force.h"
#include "tests/test_drv_support.h"

using namespace ego4o;
using namespace ego4o::drivers;
using core::ImuLocation;
using stream::ImuSample;

namespace {

constexpr int64_t kMs = 1'000'000;

// Runs the sim to its end on a virtual clock starting at 0 (so host stamps are stream times).
struct Run {
  test::CollectSink sink;
  DriverStats stats;
};
std::unique_ptr<Run> run_sim(const sim::SimConfig& cfg) {
  auto r = std::make_unique<Run>();
  VirtualClock clock(0);
  auto src = sim::make_sim_source(cfg, &clock);
  test::run_to_end(*src, r->sink);
  r->stats = src->stats();
  return r;
}

sim::SimConfig quiet(double rate_hz, double duration_s) {
  sim::SimConfig c;
  c.rate_hz = rate_hz;
  c.duration_s = duration_s;
  c.speed = 0;
  c.noise = imu::NoiseConfig::off();
  c.gyro_noise_radps = 0;
  return c;
}

sim::SimConfig parse(const std::string& yaml) {
  DriverOptions opt;
  opt.options = YAML::Load(yaml);
  opt.source_file = "sim.yaml";
  return sim::load_sim_config(opt);
}

}  // namespace

TEST_CASE("sim produces the configured rate for every sensor, on stream time") {
  for (double rate : {60.0, 100.0}) {
    auto r = run_sim(quiet(rate, 5.0));
    const auto all = r->sink.imu();
    const int expect = static_cast<int>(std::lround(5.0 * rate));
    CHECK(all.size() == static_cast<size_t>(5 * expect));
    CHECK(r->stats.samples == all.size());
    CHECK(r->stats.drops == 0);
    for (int l = 0; l < core::kNumImuLocations; ++l) {
      const auto s = test::of_location(all, static_cast<ImuLocation>(l));
      REQUIRE(s.size() == static_cast<size_t>(expect));
      for (size_t k = 0; k < s.size(); ++k) {
        CHECK(s[k].seq == k);
        CHECK(s[k].host_t_ns == core::s_to_ns(k / rate));
        CHECK(s[k].sensor_id == 1u + static_cast<uint32_t>(l));
        CHECK((s[k].flags & stream::kImuSynthetic) != 0);
        CHECK(s[k].q_world_sensor.has_value());
        CHECK(s[k].gyro_radps.has_value());
      }
    }
    const auto ev = r->sink.events();
    REQUIRE(!ev.empty());
    CHECK(ev.back().type == DriverEventType::kEndOfStream);
    CHECK(std::count_if(ev.begin(), ev.end(), [](auto& e) { return e.type == DriverEventType::kConnected; }) == 5);
  }
}

TEST_CASE("sim emits only the configured locations") {
  auto c = quiet(100, 1.0);
  c.locations = {ImuLocation::H, ImuLocation::RP};
  auto r = run_sim(c);
  std::set<ImuLocation> seen;
  for (const auto& s : r->sink.imu()) seen.insert(s.location);
  CHECK(seen == std::set<ImuLocation>{ImuLocation::H, ImuLocation::RP});
  CHECK(r->sink.imu().size() == 200);
}

TEST_CASE("sequence numbers have no gaps except configured dropouts") {
  auto c = quiet(100, 3.0);
  c.dropouts = {{ImuLocation::LW, 1.0, 3}, {ImuLocation::LW, 2.0, 1}};
  auto r = run_sim(c);
  CHECK(r->stats.drops == 4);
  const auto lw = test::of_location(r->sink.imu(), ImuLocation::LW);
  REQUIRE(lw.size() == 296);
  std::vector<uint64_t> missing;
  for (size_t k = 1; k < lw.size(); ++k) {
    for (uint64_t q = lw[k - 1].seq + 1; q < lw[k].seq; ++q) missing.push_back(q);
  }
  CHECK(missing == std::vector<uint64_t>{100, 101, 102, 200});
  for (auto l : {ImuLocation::H, ImuLocation::RW, ImuLocation::LP, ImuLocation::RP}) {
    CHECK(test::of_location(r->sink.imu(), l).size() == 300);
  }
}

TEST_CASE("the noise model's losses show as sequence gaps and are counted") {
  auto c = quiet(100, 20.0);
  c.noise = imu::NoiseConfig{};  // defaults: isolated drops and bursts
  auto r = run_sim(c);
  CHECK(r->stats.drops > 0);
  CHECK(r->stats.samples + r->stats.drops == 5u * 2000u);
  uint64_t gaps = 0;
  for (int l = 0; l < core::kNumImuLocations; ++l) {
    const auto s = test::of_location(r->sink.imu(), static_cast<ImuLocation>(l));
    for (size_t k = 1; k < s.size(); ++k) gaps += s[k].seq - s[k - 1].seq - 1;
    gaps += s.front().seq + (1999 - s.back().seq);
  }
  CHECK(gaps == r->stats.drops);
}

TEST_CASE("a disconnect window has no samples for that sensor, then samples again") {
  auto c = quiet(100, 5.0);
  c.disconnects = {{ImuLocation::LW, 2.0, 1.0}};
  auto r = run_sim(c);
  const auto lw = test::of_location(r->sink.imu(), ImuLocation::LW);
  REQUIRE(lw.size() == 400);
  size_t before = 0, after = 0;
  for (const auto& s : lw) {
    CHECK((s.host_t_ns < 2000 * kMs || s.host_t_ns >= 3000 * kMs));
    (s.host_t_ns < 2000 * kMs ? before : after)++;
  }
  CHECK(before == 200);
  CHECK(after == 200);
  for (size_t k = 0; k < lw.size(); ++k) CHECK(lw[k].seq == k);  // the sensor was off, not losing samples
  CHECK(test::of_location(r->sink.imu(), ImuLocation::RW).size() == 500);
  CHECK(r->stats.disconnects == 1);
  CHECK(r->stats.reconnects == 1);
  std::vector<std::pair<DriverEventType, int64_t>> lw_events;
  for (const auto& e : r->sink.events()) {
    if (e.location == ImuLocation::LW) lw_events.emplace_back(e.type, e.host_t_ns);
  }
  REQUIRE(lw_events.size() == 3);
  CHECK(lw_events[0] == std::make_pair(DriverEventType::kConnected, int64_t{0}));
  CHECK(lw_events[1] == std::make_pair(DriverEventType::kDisconnected, 2000 * kMs));
  CHECK(lw_events[2] == std::make_pair(DriverEventType::kConnected, 3000 * kMs));
}

TEST_CASE("at rest in the T-pose the specific force reads 9.81 up in the sensor frame") {
  SECTION("noise off: exact") {
    auto r = run_sim(quiet(100, 3.0));
    for (const auto& s : r->sink.imu()) {
      CHECK(s.acc_includes_gravity);
      CHECK((s.acc_mps2 - core::Vec3(0, 9.81, 0)).norm() < 1e-9);
      CHECK(s.q_world_sensor->angularDistance(core::Quat::Identity()) < 1e-9);
      CHECK(s.gyro_radps->norm() < 1e-9);
    }
  }
  SECTION("noise on (defaults): up to mounting tilt, bias and white noise") {
    auto c = quiet(100, 3.0);
    c.noise = imu::NoiseConfig{};
    c.gyro_noise_radps = 0.005;
    auto r = run_sim(c);
    for (int l = 0; l < core::kNumImuLocations; ++l) {
      const auto s = test::of_location(r->sink.imu(), static_cast<ImuLocation>(l));
      REQUIRE(s.size() > 250);
      core::Vec3 mean = core::Vec3::Zero();
      double gyro_max = 0;
      for (const auto& x : s) {
        mean += x.acc_mps2;
        gyro_max = std::max(gyro_max, x.gyro_radps->norm());
      }
      mean /= static_cast<double>(s.size());
      CHECK(std::abs(mean.norm() - 9.81) < 0.3);  // bias <= 0.2 m/s^2
      CHECK(mean.y() > 9.6);                      // mounting tilt <= 5 deg
      CHECK(gyro_max < 0.05);
    }
  }
}

TEST_CASE("tpose-then-walk walks after the hold: wrists swing and accelerate") {
  auto r = run_sim(quiet(100, 12.0));
  const auto lw = test::of_location(r->sink.imu(), ImuLocation::LW);
  double max_dev = 0, max_angle = 0;
  for (const auto& s : lw) {
    const double t = core::ns_to_s(s.host_t_ns);
    if (t < sim::kTposeHoldS - 0.2) {
      CHECK((s.acc_mps2 - core::Vec3(0, 9.81, 0)).norm() < 1e-6);
    } else if (t > sim::kTposeHoldS + sim::kArmsDownS + 2.0) {
      max_dev = std::max(max_dev, (s.acc_mps2.norm() - 9.81));
      max_angle = std::max(max_angle, s.q_world_sensor->angularDistance(core::Quat::Identity()));
    }
  }
  CHECK(max_dev > 1.0);    // arm swing adds well over 1 m/s^2
  CHECK(max_angle > 1.2);  // arms are down (~80 deg from the T-pose) and swinging
  CHECK(max_angle < 2.2);
}

TEST_CASE("sim is deterministic per seed") {
  auto c = quiet(100, 6.0);
  c.noise = imu::NoiseConfig{};
  c.timestamp_jitter_ms = 2.0;
  c.gyro_noise_radps = 0.01;
  const auto a = run_sim(c)->sink.imu();
  const auto b = run_sim(c)->sink.imu();
  REQUIRE(a.size() == b.size());
  for (size_t i = 0; i < a.size(); ++i) REQUIRE(test::same_sample(a[i], b[i]));
  c.seed = 2;
  const auto d = run_sim(c)->sink.imu();
  size_t differ = 0;
  for (size_t i = 0; i < std::min(a.size(), d.size()); ++i) differ += !test::same_sample(a[i], d[i]);
  CHECK(differ > a.size() / 2);
}

TEST_CASE("host stamp jitter stays within 0.45 periods and keeps each sensor's stamps increasing") {
  auto c = quiet(100, 4.0);
  c.timestamp_jitter_ms = 50.0;  // far more than a period: clamped
  auto r = run_sim(c);
  const auto h = test::of_location(r->sink.imu(), ImuLocation::H);
  bool any_off = false;
  for (size_t k = 0; k < h.size(); ++k) {
    const int64_t nominal = static_cast<int64_t>(k) * 10 * kMs;
    CHECK(std::llabs(h[k].host_t_ns - nominal) <= static_cast<int64_t>(4.5 * kMs) + 1);
    any_off |= h[k].host_t_ns != nominal;
    if (k > 0) CHECK(h[k].host_t_ns > h[k - 1].host_t_ns);
    CHECK(h[k].device_t_ns == nominal);  // the device clock itself is exact
  }
  CHECK(any_off);
}

TEST_CASE("in real time no host stamp is later than the sample's delivery") {
  // The stamp error goes both ways; delivered at its nominal time, a sample stamped ahead of the clock read
  // as a negative latency in the daemon's status. Live, the stamps are shifted back by the largest error.
  struct ArrivalSink final : drivers::SampleSink {
    std::mutex m;
    std::vector<std::pair<int64_t, int64_t>> stamp_arrival_ns;
    void push_imu(const stream::ImuSample& s) override {
      const int64_t now = core::now_ns();
      std::lock_guard lock(m);
      stamp_arrival_ns.emplace_back(s.host_t_ns, now);
    }
    void push_frame(const stream::CameraFrame&) override {}
    void push_event(const drivers::DriverEvent&) override {}
  };
  auto c = quiet(100, 0.3);
  c.speed = 1;
  c.timestamp_jitter_ms = 50.0;  // clamped to 0.45 periods, both ways
  ArrivalSink sink;
  auto src = sim::make_sim_source(c);
  REQUIRE(src->live_stamps());
  src->start(sink);
  while (!src->finished()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  src->stop();
  REQUIRE(sink.stamp_arrival_ns.size() == 150);
  for (const auto& [stamp, arrival] : sink.stamp_arrival_ns) CHECK(stamp <= arrival);
}

TEST_CASE("free-acceleration output and a device world with a yaw") {
  auto c = quiet(100, 8.0);
  c.world_yaw_deg = 90.0;
  const auto f = run_sim(c)->sink.imu();
  c.acc = sim::AccOutput::kFreeAcceleration;
  const auto a = run_sim(c)->sink.imu();
  REQUIRE(f.size() == a.size());
  const core::Quat yaw90 = core::matrix_to_quat(core::rot_y(M_PI / 2));
  for (size_t i = 0; i < f.size(); ++i) {
    CHECK(!a[i].acc_includes_gravity);
    // The same sample both ways: free = R_devworld_sensor f + g (the yaw is about the up axis).
    const core::Mat3 R = core::quat_to_matrix(*f[i].q_world_sensor);
    CHECK((imu::specific_force_to_free(f[i].acc_mps2, R) - a[i].acc_mps2).norm() < 1e-9);
    if (f[i].host_t_ns < 3000 * kMs) {
      CHECK(f[i].q_world_sensor->angularDistance(yaw90) < 1e-9);
      CHECK(a[i].acc_mps2.norm() < 1e-9);
    }
  }
}

TEST_CASE("the device tick counter rolls over and is unwrapped") {
  auto c = quiet(100, 3.0);
  c.device_tick_hz = 10000;
  c.device_tick_bits = 16;      // wraps every 6.5536 s ...
  c.device_tick_start = 65000;  // ... the first time after 0.0536 s
  auto r = run_sim(c);
  const auto s = test::of_location(r->sink.imu(), ImuLocation::RP);
  REQUIRE(s.size() == 300);
  for (size_t k = 0; k < s.size(); ++k) {
    CHECK(s[k].device_t_ns == static_cast<int64_t>(k) * 10 * kMs);
    CHECK((s[k].flags & stream::kImuOutOfOrder) == 0);
  }
}

TEST_CASE("looping repeats the clip; without loop one pass ends the stream") {
  auto c = quiet(100, 12.0);
  c.motion = "builtin:walk";  // 10 cycles of 1.1 s: 1100 ticks per pass
  const auto lw = test::of_location(run_sim(c)->sink.imu(), ImuLocation::LW);
  REQUIRE(lw.size() == 1200);
  CHECK(lw[1100].acc_mps2 == lw[0].acc_mps2);
  CHECK(lw[1150].q_world_sensor->coeffs() == lw[50].q_world_sensor->coeffs());
  // The seam is smooth: the jump from the last sample to the first is like any other step.
  const double seam = lw[1100].q_world_sensor->angularDistance(*lw[1099].q_world_sensor);
  const double step = lw[600].q_world_sensor->angularDistance(*lw[599].q_world_sensor);
  CHECK(seam < 3 * step + 1e-3);

  auto once = quiet(100, 0.0);
  once.loop = false;
  auto r = run_sim(once);
  // tpose-then-walk: 3.5 + 1 + 8 x 1.1 s = 13.3 s, every tick of it inclusive.
  CHECK(test::of_location(r->sink.imu(), ImuLocation::H).size() == 1331);
  CHECK(r->sink.events().back().type == DriverEventType::kEndOfStream);
}

TEST_CASE("speed 1 paces on the steady clock, speed 0 runs fast, stop() ends a run at once") {
  auto c = quiet(100, 0.3);
  c.speed = 1;
  {
    test::CollectSink sink;
    auto src = sim::make_sim_source(c);
    const auto t0 = std::chrono::steady_clock::now();
    test::run_to_end(*src, sink);
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    CHECK(wall_s > 0.27);  // 30 ticks at 10 ms: the last one is due at 0.29 s
    CHECK(sink.imu().size() == 150);
  }
  {
    auto fast = quiet(100, 60.0);
    test::CollectSink sink;
    auto src = sim::make_sim_source(fast);  // speed 0: its own virtual clock
    const auto t0 = std::chrono::steady_clock::now();
    test::run_to_end(*src, sink);
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    CHECK(sink.imu().size() == 30000);
    CHECK(wall_s < 5.0);
    WARN("sim speed 0: 60 s x 5 sensors at 100 Hz in " << wall_s << " s");
  }
  {
    auto forever = quiet(100, 0.0);
    forever.speed = 1;
    test::CollectSink sink;
    auto src = sim::make_sim_source(forever);
    src->start(sink);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const auto t0 = std::chrono::steady_clock::now();
    src->stop();
    CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::milliseconds(100));
    CHECK(!src->finished());
    const auto n = sink.imu().size();
    CHECK(n > 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    CHECK(sink.imu().size() == n);  // nothing after stop()
    for (const auto& e : sink.events()) CHECK(e.type != DriverEventType::kEndOfStream);
  }
}

TEST_CASE("sim config: every key parses, errors name file:line:key") {
  const auto c = parse(R"(
locations: [LW, RW]
rate_hz: 100
motion: builtin:walk
loop: false
noise: {acc_bias_max_mps2: 0.1, drop_prob: 0}
seed: 7
timestamp_jitter_ms: 1.5
dropouts: [{location: LW, at_s: 1, samples: 2}]
disconnect: [{location: RW, at_s: 5, for_s: 2}]
speed: 0
duration_s: 10
acc: free
world_yaw_deg: 30
gyro: false
gyro_noise_radps: 0.01
device_tick_hz: 32768
device_tick_bits: 24
device_tick_start: 100
sensor_id_base: 10
)");
  CHECK(c.locations == std::vector<ImuLocation>{ImuLocation::LW, ImuLocation::RW});
  CHECK(c.rate_hz == 100);
  CHECK(c.motion == "builtin:walk");
  CHECK(!c.loop);
  CHECK(c.noise.enabled);
  CHECK(c.noise.acc_bias_max_mps2 == 0.1);
  CHECK(c.noise.drop_prob == 0);
  CHECK(c.seed == 7);
  CHECK(c.timestamp_jitter_ms == 1.5);
  REQUIRE(c.dropouts.size() == 1);
  CHECK(c.dropouts[0].samples == 2);
  REQUIRE(c.disconnects.size() == 1);
  CHECK(c.disconnects[0].location == ImuLocation::RW);
  CHECK(c.disconnects[0].for_s == 2);
  CHECK(c.speed == 0);
  CHECK(c.acc == sim::AccOutput::kFreeAcceleration);
  CHECK(c.world_yaw_deg == 30);
  CHECK(!c.gyro);
  CHECK(c.device_tick_bits == 24);
  CHECK(c.sensor_id_base == 10);

  CHECK(!parse("noise: off\n").noise.enabled);
  CHECK(parse("noise: true\n").noise.enabled);
  CHECK(parse("{}").locations.size() == 5);
  CHECK(parse("").rate_hz == 60);

  auto fails = [](const std::string& yaml, const std::string& what) {
    CHECK_THROWS_WITH(parse(yaml), Catch::Contains(what));
  };
  fails("rate_hz: 100\nrat_hz: 5\n", "sim.yaml:2: key 'options.rat_hz' is not a known setting");
  fails("locations: [H, XX]\n", "sim.yaml:1: key 'options.locations' has 'XX'");
  fails("locations: [H, H]\n", "key 'options.locations' must not repeat");
  fails("rate_hz: 0\n", "sim.yaml:1: key 'options.rate_hz' must be in [1, 2000]");
  fails("rate_hz: fast\n", "key 'options.rate_hz' has the wrong type");
  fails("noise:\n  acc_bias: 1\n", "sim.yaml:2: key 'options.noise.acc_bias' is not a known setting");
  fails("disconnect:\n  - {location: LW, at_s: 1}\n", "sim.yaml:2: key 'options.disconnect[0].for_s' is required");
  fails("disconnect:\n  - {location: XY, at_s: 1, for_s: 1}\n", "key 'options.disconnect[0].location' must be one of");
  fails("acc: raw\n", "key 'options.acc' must be specific_force or free");
  fails("speed: -1\n", "key 'options.speed' must be >= 0");
  fails("device_tick_bits: 16\ndevice_tick_start: 70000\n", "key 'options.device_tick_start' must be below");
}

TEST_CASE("motion errors: unknown builtins list the known ones; missing files name the path") {
  auto c = quiet(100, 1);
  c.motion = "builtin:dance";
  CHECK_THROWS_WITH(sim::make_sim_source(c), Catch::Contains("builtin:tpose, builtin:walk, builtin:tpose-then-walk"));
  c.motion = "/nonexistent/clip.bvh";
  CHECK_THROWS_WITH(sim::make_sim_source(c), Catch::Contains("/nonexistent/clip.bvh"));
}

TEST_CASE("the builtin motions are SMPL-22 with the T-pose at identity") {
  for (auto name : sim::builtin_motion_names()) {
    const auto m = sim::make_builtin_motion(name, 60.0);
    REQUIRE(m.motion.joints.joints == core::kBodyJoints);
    REQUIRE(m.motion.frames() > 300);
    double min_y = 1e9;
    for (int j = 0; j < core::kBodyJoints; ++j) min_y = std::min(min_y, m.motion.joints.at(0, j).y());
    CHECK(std::abs(min_y) < 0.05);  // feet on the floor
  }
  const auto tw = sim::make_builtin_motion("tpose-then-walk", 60.0);
  for (int j = 0; j < core::kBodyJoints; ++j) CHECK(tw.motion.rot(60, j).isIdentity(1e-12));
}

TEST_CASE("sim stamps are live only in real time on a steady clock") {
  sim::SimConfig c = quiet(60, 1);
  c.speed = 1;
  CHECK(sim::make_sim_source(c)->live_stamps());
  VirtualClock virtual_clock(0);
  CHECK_FALSE(sim::make_sim_source(c, &virtual_clock)->live_stamps());
  SteadyClock steady;
  CHECK(sim::make_sim_source(c, &steady)->live_stamps());
  for (double speed : {0.0, 0.5, 4.0}) {
    c.speed = speed;
    INFO("speed " << speed);
    CHECK_FALSE(sim::make_sim_source(c)->live_stamps());
  }
}
