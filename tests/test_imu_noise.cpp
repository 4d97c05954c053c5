// The IMU noise model: off is identity, a seed is deterministic, and each source has its configured size.
#include <catch2/catch.hpp>

#include <cmath>

#include "pipeline/core/clock.h"
#include "pipeline/core/config.h"
#include "pipeline/imu/imu.h"

using namespace ego4o;
using core::Mat3;
using core::Vec3;

namespace {

constexpr double kDeg = M_PI / 180.0;

// Every source switched off but the model enabled: the starting point for measuring one source.
imu::NoiseConfig silent() {
  imu::NoiseConfig c;
  c.acc_noise_density_ug_rthz = 0.0;
  c.acc_bias_min_mps2 = c.acc_bias_max_mps2 = 0.0;
  c.acc_bias_walk_mps2_rts = 0.0;
  c.ori_white_deg = 0.0;
  c.ori_error_deg = 0.0;
  c.yaw_drift_min_deg_min = c.yaw_drift_max_deg_min = 0.0;
  c.mount_max_deg = 0.0;
  c.heading_max_deg = 0.0;
  c.timestamp_jitter_ms = 0.0;
  c.drop_prob = 0.0;
  c.drop_burst_rate_hz = 0.0;
  return c;
}

// A sensor set at rest, each in its own orientation, or moving when `moving`.
imu::ImuTracks rest_tracks(double fps, int frames, bool moving = false) {
  auto tr = imu::ImuTracks::allocate(fps, frames);
  for (int s = 0; s < core::kNumImuLocations; ++s) {
    for (int k = 0; k < frames; ++k) {
      const double t = k / fps;
      tr.sensor[s].R_world_sensor[k] =
          core::axis_angle_to_matrix(Vec3(0.3 * s, -0.5, 0.2 * s) + (moving ? Vec3(0, t, 0) : Vec3::Zero()));
      if (moving) tr.sensor[s].acc_world_mps2[k] = Vec3(std::sin(3 * t + s), std::cos(2 * t), 0.5);
    }
  }
  return tr;
}

bool same(const imu::ImuTracks& a, const imu::ImuTracks& b) {
  if (a.frames != b.frames || a.fps != b.fps) return false;
  for (int s = 0; s < core::kNumImuLocations; ++s) {
    if (a.sensor[s].t_ns != b.sensor[s].t_ns || a.sensor[s].valid != b.sensor[s].valid) return false;
    for (int k = 0; k < a.frames; ++k) {
      if (a.sensor[s].acc_world_mps2[k] != b.sensor[s].acc_world_mps2[k]) return false;
      if (a.sensor[s].R_world_sensor[k] != b.sensor[s].R_world_sensor[k]) return false;
    }
  }
  return true;
}

// The sensor-frame error of the specific force, per sample, from noisy tracks and their clean source.
std::vector<Vec3> force_errors(const imu::SensorTrack& noisy, const imu::SensorTrack& clean) {
  std::vector<Vec3> e;
  for (size_t k = 0; k < noisy.valid.size(); ++k) {
    if (!noisy.valid[k]) continue;
    e.push_back(imu::free_to_specific_force(noisy.acc_world_mps2[k], noisy.R_world_sensor[k]) -
                imu::free_to_specific_force(clean.acc_world_mps2[k], clean.R_world_sensor[k]));
  }
  return e;
}

double axis_std(const std::vector<Vec3>& v) {  // pooled over the three axes, about the mean
  Vec3 mean = Vec3::Zero();
  for (const auto& x : v) mean += x;
  mean /= static_cast<double>(v.size());
  double sq = 0.0;
  for (const auto& x : v) sq += (x - mean).squaredNorm();
  return std::sqrt(sq / (3.0 * v.size()));
}

}  // namespace

TEST_CASE("noise off leaves the tracks untouched; all sources at zero is the identity", "[imu][noise]") {
  const auto clean = rest_tracks(100.0, 500, true);
  auto off = clean;
  imu::apply_noise(off, imu::NoiseConfig::off(), 7);
  CHECK(same(off, clean));
  auto zero = clean;
  imu::apply_noise(zero, silent(), 7);
  for (int s = 0; s < core::kNumImuLocations; ++s) {
    CHECK(zero.sensor[s].t_ns == clean.sensor[s].t_ns);
    for (int k = 0; k < clean.frames; ++k) {
      REQUIRE(zero.sensor[s].valid[k] == 1);
      REQUIRE((zero.sensor[s].acc_world_mps2[k] - clean.sensor[s].acc_world_mps2[k]).norm() < 1e-12);
      REQUIRE((zero.sensor[s].R_world_sensor[k] - clean.sensor[s].R_world_sensor[k]).norm() < 1e-12);
    }
  }
}

TEST_CASE("noise is deterministic for a seed, streaming equals batch", "[imu][noise]") {
  const auto clean = rest_tracks(60.0, 3000, true);
  auto a = clean, b = clean, c = clean;
  imu::apply_noise(a, imu::NoiseConfig{}, 1234);
  imu::apply_noise(b, imu::NoiseConfig{}, 1234);
  imu::apply_noise(c, imu::NoiseConfig{}, 1235);
  CHECK(same(a, b));
  CHECK_FALSE(same(a, c));
  CHECK_FALSE(same(a, clean));
  // The simulated wearer's path: one SensorNoise per sensor, one step per sample.
  for (int s = 0; s < core::kNumImuLocations; ++s) {
    imu::SensorNoise n(imu::NoiseConfig{}, 1234, static_cast<core::ImuLocation>(s), 60.0);
    int64_t prev = 0;
    for (int k = 0; k < clean.frames; ++k) {
      const double dt = k == 0 ? 0.0 : core::ns_to_s(clean.sensor[s].t_ns[k] - prev);
      prev = clean.sensor[s].t_ns[k];
      const auto out = n.step(clean.sensor[s].acc_world_mps2[k], clean.sensor[s].R_world_sensor[k], dt);
      REQUIRE(out.valid == (a.sensor[s].valid[k] == 1));
      REQUIRE(a.sensor[s].t_ns[k] == clean.sensor[s].t_ns[k] + out.t_offset_ns);
      if (!out.valid) continue;
      REQUIRE(out.acc_world_mps2 == a.sensor[s].acc_world_mps2[k]);
      REQUIRE(out.R_world_sensor == a.sensor[s].R_world_sensor[k]);
      // The raw form the driver receives converts to the same free acceleration.
      REQUIRE((imu::specific_force_to_free(out.f_sensor_mps2, out.R_world_sensor) - out.acc_world_mps2).norm() < 1e-12);
    }
  }
  // Sources draw from their own streams: switching one off leaves another's realisation alone.
  auto cfg = silent();
  cfg.acc_noise_density_ug_rthz = 150.0;
  auto only_white = clean;
  imu::apply_noise(only_white, cfg, 99);
  cfg.mount_max_deg = 5.0;
  auto white_and_mount = clean;
  imu::apply_noise(white_and_mount, cfg, 99);
  const auto e1 = force_errors(only_white.sensor[2], clean.sensor[2]);
  const auto e2 = force_errors(white_and_mount.sensor[2], clean.sensor[2]);
  // With a mounting rotation the same white noise appears in the rotated sensor frame.
  REQUIRE(e1.size() == e2.size());
  CHECK(std::abs(e1[10].norm() - (e2[10] - (imu::free_to_specific_force(clean.sensor[2].acc_world_mps2[10],
                                                                        white_and_mount.sensor[2].R_world_sensor[10]) -
                                            imu::free_to_specific_force(clean.sensor[2].acc_world_mps2[10],
                                                                        clean.sensor[2].R_world_sensor[10])))
                                     .norm()) < 1e-9);
}

TEST_CASE("accelerometer white noise has the std of its density", "[imu][noise]") {
  for (double fps : {100.0, 30.0}) {
    const auto clean = rest_tracks(fps, static_cast<int>(600 * fps));
    auto cfg = silent();
    cfg.acc_noise_density_ug_rthz = 150.0;
    auto noisy = clean;
    imu::apply_noise(noisy, cfg, 5);
    const double expected = 150e-6 * 9.80665 * std::sqrt(fps / 2.0);
    for (int s = 0; s < core::kNumImuLocations; ++s) {
      const auto e = force_errors(noisy.sensor[s], clean.sensor[s]);
      const double sd = axis_std(e);
      INFO("fps " << fps << " sensor " << s << ": std " << sd << " m/s^2, expected " << expected);
      CHECK(sd == Approx(expected).epsilon(0.03));
      // No orientation change from accelerometer noise.
      CHECK(noisy.sensor[s].R_world_sensor[17] == clean.sensor[s].R_world_sensor[17]);
    }
  }
}

TEST_CASE("accelerometer bias: magnitude in the configured range, constant; its random walk grows as sqrt(t)",
          "[imu][noise]") {
  auto cfg = silent();
  cfg.acc_bias_min_mps2 = 0.05;
  cfg.acc_bias_max_mps2 = 0.20;
  const auto clean = rest_tracks(50.0, 100);
  double lo = 1e9, hi = 0.0;
  for (uint64_t seed = 0; seed < 100; ++seed) {
    auto noisy = clean;
    imu::apply_noise(noisy, cfg, seed);
    for (int s = 0; s < core::kNumImuLocations; ++s) {
      const auto e = force_errors(noisy.sensor[s], clean.sensor[s]);
      REQUIRE(axis_std(e) < 1e-12);  // constant
      const double b = e[0].norm();
      REQUIRE(b >= 0.05 - 1e-12);
      REQUIRE(b <= 0.20 + 1e-12);
      imu::SensorNoise n(cfg, seed, static_cast<core::ImuLocation>(s), 50.0);
      REQUIRE((n.draw().acc_bias_mps2 - e[0]).norm() < 1e-12);
      lo = std::min(lo, b);
      hi = std::max(hi, b);
    }
  }
  INFO("bias magnitudes over 500 draws in [" << lo << ", " << hi << "] m/s^2");
  CHECK(lo < 0.06);
  CHECK(hi > 0.19);

  auto walk = silent();
  walk.acc_bias_walk_mps2_rts = 0.002;
  const auto long_clean = rest_tracks(10.0, 6001);  // 600 s
  std::vector<Vec3> ends;
  for (uint64_t seed = 0; seed < 100; ++seed) {
    auto noisy = long_clean;
    imu::apply_noise(noisy, walk, seed);
    for (int s = 0; s < core::kNumImuLocations; ++s)
      ends.push_back(force_errors(noisy.sensor[s], long_clean.sensor[s]).back());
  }
  double sq = 0.0;
  for (const auto& e : ends) sq += e.squaredNorm();
  const double sd = std::sqrt(sq / (3.0 * ends.size()));
  INFO("bias walk after 600 s: std " << sd << ", expected " << 0.002 * std::sqrt(600.0));
  CHECK(sd == Approx(0.002 * std::sqrt(600.0)).epsilon(0.1));
}

TEST_CASE("mounting rotations stay within the configured degrees", "[imu][noise]") {
  auto cfg = silent();
  cfg.mount_max_deg = 5.0;
  const auto clean = rest_tracks(50.0, 50, true);
  double max_deg = 0.0, sum_deg = 0.0;
  int count = 0;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    auto noisy = clean;
    imu::apply_noise(noisy, cfg, seed);
    for (int s = 0; s < core::kNumImuLocations; ++s) {
      const Mat3 mount = imu::SensorNoise(cfg, seed, static_cast<core::ImuLocation>(s), 50.0).draw().R_bone_sensor;
      for (int k = 0; k < clean.frames; ++k) {
        // R_reported = R_world_bone * R_bone_sensor: constant in the bone frame.
        const Mat3 in_bone = clean.sensor[s].R_world_sensor[k].transpose() * noisy.sensor[s].R_world_sensor[k];
        REQUIRE((in_bone - mount).norm() < 1e-12);
        // Free acceleration is unaffected by a mounting rotation alone (the lever arm is the site).
        REQUIRE((noisy.sensor[s].acc_world_mps2[k] - clean.sensor[s].acc_world_mps2[k]).norm() < 1e-12);
      }
      const double deg =
          core::rotation_angle_between(clean.sensor[s].R_world_sensor[0], noisy.sensor[s].R_world_sensor[0]) / kDeg;
      REQUIRE(deg <= 5.0 + 1e-9);
      max_deg = std::max(max_deg, deg);
      sum_deg += deg;
      ++count;
    }
  }
  // The angle is uniform in [0, 5] deg: its mean from many more draws (the constructor alone).
  for (uint64_t seed = 200; seed < 5200; ++seed) {
    for (int s = 0; s < core::kNumImuLocations; ++s) {
      const Mat3 mount = imu::SensorNoise(cfg, seed, static_cast<core::ImuLocation>(s), 50.0).draw().R_bone_sensor;
      sum_deg += core::matrix_to_axis_angle(mount).norm() / kDeg;
      ++count;
    }
  }
  INFO("mounting angle over " << count << " draws: mean " << sum_deg / count << " deg, max of the applied " << max_deg);
  CHECK(max_deg > 4.8);
  CHECK(sum_deg / count == Approx(2.5).epsilon(0.02));
}

TEST_CASE("orientation: yaw drift at its rate, tilt errors leak gravity, white jitter and slow error sizes",
          "[imu][noise]") {
  const double fps = 50.0;
  const auto clean = rest_tracks(fps, static_cast<int>(60 * fps) + 1);  // 60 s
  {
    auto cfg = silent();
    cfg.yaw_drift_min_deg_min = 1.0;
    cfg.yaw_drift_max_deg_min = 6.0;
    double lo = 1e9, hi = 0.0;
    for (uint64_t seed = 0; seed < 40; ++seed) {
      auto noisy = clean;
      imu::apply_noise(noisy, cfg, seed);
      for (int s = 0; s < core::kNumImuLocations; ++s) {
        const auto& n = noisy.sensor[s];
        const auto& c = clean.sensor[s];
        const Mat3 err = n.R_world_sensor.back() * c.R_world_sensor.back().transpose();  // world-frame error
        const Vec3 rv = core::matrix_to_axis_angle(err);
        REQUIRE(std::abs(rv.x()) < 1e-9);  // a pure yaw
        REQUIRE(std::abs(rv.z()) < 1e-9);
        const double deg = std::abs(rv.y()) / kDeg;  // after one minute = the rate in deg/min
        REQUIRE(deg >= 1.0 - 1e-6);
        REQUIRE(deg <= 6.0 + 1e-6);
        lo = std::min(lo, deg);
        hi = std::max(hi, deg);
        // Yaw turns about gravity: no gravity leaks into the free acceleration of a resting sensor.
        REQUIRE(n.acc_world_mps2.back().norm() < 1e-9);
      }
    }
    INFO("yaw drift over 200 draws in [" << lo << ", " << hi << "] deg/min");
    CHECK(lo < 1.5);
    CHECK(hi > 5.5);
  }
  {
    // Slow error: stationary std per axis from the first sample over many clips.
    auto cfg = silent();
    cfg.ori_error_deg = 2.0;
    std::vector<Vec3> first;
    double leak_ratio_max = 0.0;
    for (uint64_t seed = 0; seed < 400; ++seed) {
      auto noisy = clean;
      imu::apply_noise(noisy, cfg, seed);
      for (int s = 0; s < core::kNumImuLocations; ++s) {
        const Mat3 err = noisy.sensor[s].R_world_sensor[0] * clean.sensor[s].R_world_sensor[0].transpose();
        const Vec3 rv = core::matrix_to_axis_angle(err);
        first.push_back(rv / kDeg);
        // A tilt error turns gravity into fake horizontal acceleration: |a| = 9.81 * 2 sin(tilt / 2).
        const Vec3 g_est = err * Vec3::UnitY();
        const double tilt = std::acos(std::clamp(g_est.y(), -1.0, 1.0));
        const double a = noisy.sensor[s].acc_world_mps2[0].norm();
        REQUIRE(a == Approx(9.81 * 2.0 * std::sin(tilt / 2.0)).margin(1e-9));
        leak_ratio_max = std::max(leak_ratio_max, a);
      }
    }
    const double sd = axis_std(first);
    INFO("slow orientation error: per-axis std " << sd << " deg (configured 2), max gravity leak " << leak_ratio_max
                                                 << " m/s^2");
    CHECK(sd == Approx(2.0).epsilon(0.1));
    CHECK(leak_ratio_max > 0.5);
  }
  {
    auto cfg = silent();
    cfg.ori_white_deg = 0.5;
    auto noisy = clean;
    imu::apply_noise(noisy, cfg, 3);
    std::vector<Vec3> rv;
    for (int s = 0; s < core::kNumImuLocations; ++s) {
      for (int k = 0; k < clean.frames; ++k) {
        rv.push_back(core::matrix_to_axis_angle(noisy.sensor[s].R_world_sensor[k] *
                                                clean.sensor[s].R_world_sensor[k].transpose()) /
                     kDeg);
      }
    }
    INFO("orientation white jitter: per-axis std " << axis_std(rv) << " deg (configured 0.5)");
    CHECK(axis_std(rv) == Approx(0.5).epsilon(0.03));
  }
  {
    auto cfg = silent();
    cfg.heading_max_deg = 180.0;
    auto noisy = clean;
    imu::apply_noise(noisy, cfg, 11);
    const Mat3 e0 = noisy.sensor[0].R_world_sensor[0] * clean.sensor[0].R_world_sensor[0].transpose();
    const double yaw = core::matrix_to_axis_angle(e0).y();
    CHECK(std::abs(yaw) > 1e-3);
    for (int s = 0; s < core::kNumImuLocations; ++s) {  // the same yaw for all sensors of the clip
      REQUIRE((noisy.sensor[s].R_world_sensor[100] - core::rot_y(yaw) * clean.sensor[s].R_world_sensor[100]).norm() <
              1e-12);
    }
  }
}

TEST_CASE("timestamp jitter and dropped samples at their configured rates", "[imu][noise]") {
  // One hour at 100 Hz per sensor, streamed through SensorNoise (the same code as apply_noise, which
  // the determinism test compares sample by sample) so that nothing large is stored.
  const double fps = 100.0;
  const int frames = static_cast<int>(3600 * fps);
  struct Stats {
    double drop_rate = 0.0, jitter_std_ms = 0.0, jitter_worst_ms = 0.0;
    int longest = 0;
  };
  auto run = [&](const imu::NoiseConfig& cfg, uint64_t seed) {
    Stats st;
    size_t dropped = 0, total = 0;
    double sq = 0.0;
    for (int s = 0; s < core::kNumImuLocations; ++s) {
      imu::SensorNoise n(cfg, seed, static_cast<core::ImuLocation>(s), fps);
      int burst = 0;
      for (int k = 0; k < frames; ++k) {
        const auto out = n.step(Vec3::Zero(), Mat3::Identity(), k == 0 ? 0.0 : 1.0 / fps);
        ++total;
        const double j_ms = static_cast<double>(out.t_offset_ns) * 1e-6;
        sq += j_ms * j_ms;
        st.jitter_worst_ms = std::max(st.jitter_worst_ms, std::abs(j_ms));
        if (out.valid) {
          burst = 0;
          continue;
        }
        ++dropped;
        st.longest = std::max(st.longest, ++burst);
      }
    }
    st.drop_rate = static_cast<double>(dropped) / total;
    st.jitter_std_ms = std::sqrt(sq / total);
    return st;
  };
  {
    auto cfg = silent();
    cfg.timestamp_jitter_ms = 1.0;
    const Stats st = run(cfg, 21);
    INFO("stamp jitter std " << st.jitter_std_ms << " ms, worst " << st.jitter_worst_ms << " ms");
    CHECK(st.jitter_std_ms == Approx(1.0).epsilon(0.02));
    CHECK(st.jitter_worst_ms <= 4.5 + 1e-6);  // clamped to 0.45 periods
    CHECK(st.drop_rate == 0.0);
  }
  {
    auto cfg = silent();
    cfg.drop_prob = 0.005;
    const Stats st = run(cfg, 8);
    INFO("isolated drops: rate " << st.drop_rate << " (configured 0.005), longest run " << st.longest);
    CHECK(st.drop_rate == Approx(0.005).epsilon(0.05));
    CHECK(st.longest <= 4);
  }
  {
    auto cfg = silent();
    cfg.drop_burst_rate_hz = 0.05;
    cfg.drop_burst_min_s = 0.05;
    cfg.drop_burst_max_s = 0.30;
    // A burst covers the samples in [start, start + length): ~length * fps + 0.5 samples on average;
    // bursts start at 0.05 / s of the time outside bursts.
    const double per_burst_s = 0.175 + 0.5 / fps;
    const double expected = 0.05 * per_burst_s / (1.0 + 0.05 * per_burst_s);
    const Stats st = run(cfg, 9);
    INFO("bursts: rate " << st.drop_rate << " (expected " << expected << "), longest run " << st.longest << " samples");
    CHECK(st.drop_rate == Approx(expected).epsilon(0.15));
    CHECK(st.longest >= 25);
    CHECK(st.longest <= 62);  // one burst is <= 31 samples; a second may start right after it
  }
  {
    const Stats st = run(imu::NoiseConfig{}, 10);
    INFO("defaults: drop rate " << st.drop_rate << ", longest run " << st.longest);
    CHECK(st.drop_rate > 0.01);
    CHECK(st.drop_rate < 0.02);
  }
  {
    // In a clip: dropped samples are zeros and the stamps stay increasing.
    const auto clean = rest_tracks(fps, 6000);
    auto noisy = clean;
    imu::apply_noise(noisy, imu::NoiseConfig{}, 12);
    imu::check_tracks(noisy);
    int dropped = 0;
    for (const auto& tr : noisy.sensor) {
      for (int k = 0; k < noisy.frames; ++k) {
        if (tr.valid[k]) continue;
        ++dropped;
        REQUIRE(tr.R_world_sensor[k] == Mat3::Zero());
        REQUIRE(tr.acc_world_mps2[k] == Vec3::Zero());
      }
    }
    CHECK(dropped > 0);
  }
}

TEST_CASE("noise config: validation and YAML", "[imu][noise]") {
  CHECK_NOTHROW(imu::NoiseConfig{}.validate());
  auto bad = imu::NoiseConfig{};
  bad.acc_bias_min_mps2 = 0.5;
  CHECK_THROWS_WITH(bad.validate(), Catch::Contains("acc_bias_min_mps2"));
  bad = imu::NoiseConfig{};
  bad.drop_prob = 1.5;
  CHECK_THROWS_AS(bad.validate(), std::invalid_argument);
  CHECK_THROWS_AS(imu::SensorNoise(bad, 1, core::ImuLocation::H, 60.0), std::invalid_argument);

  auto r = core::ConfigReader::from_string("enabled: true\nmount_max_deg: 3.5\ndrop_prob: 0.01\n", "noise.yaml");
  const auto c = imu::load_noise_config(r);
  CHECK(c.mount_max_deg == 3.5);
  CHECK(c.drop_prob == 0.01);
  CHECK(c.acc_noise_density_ug_rthz == imu::NoiseConfig{}.acc_noise_density_ug_rthz);
  auto typo = core::ConfigReader::from_string("mount_max_dg: 3\n", "noise.yaml");
  CHECK_THROWS_AS(imu::load_noise_config(typo), core::ConfigError);
  auto range = core::ConfigReader::from_string("a: 1\nyaw_drift_min_deg_min: 9\n", "noise.yaml");
  try {
    range.get("a", bad.mount_max_deg);
    imu::load_noise_config(range);
    FAIL("expected a ConfigError");
  } catch (const core::ConfigError& e) {
    CHECK(e.key() == "yaw_drift_min_deg_min");
    CHECK(e.line() == 2);
  }
}

TEST_CASE("the dataset chain: synthesise, device rate, noise, 30 Hz", "[imu][noise]") {
  // A static T-pose makes every error visible: clean free acceleration is zero.
  auto tracks = rest_tracks(120.0, 120 * 20);
  auto dev = imu::resample(tracks, 60.0);
  imu::apply_noise(dev, imu::NoiseConfig{}, 2024);
  const auto out = imu::resample(dev, 30.0);
  imu::check_tracks(out);
  size_t valid = 0, total = 0;
  double sq = 0.0;
  for (const auto& s : out.sensor) {
    for (int k = 0; k < out.frames; ++k) {
      ++total;
      if (!s.valid[k]) continue;
      ++valid;
      sq += s.acc_world_mps2[k].squaredNorm();
    }
  }
  const double rms = std::sqrt(sq / valid);
  INFO("defaults at rest: valid " << static_cast<double>(valid) / total << ", free-acc rms " << rms << " m/s^2");
  CHECK(static_cast<double>(valid) / total > 0.97);
  // Bias 0.05-0.2 plus gravity leaking through ~1-2 deg of tilt error: a few tenths of m/s^2.
  CHECK(rms > 0.05);
  CHECK(rms < 1.0);
}
