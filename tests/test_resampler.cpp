// Resampler: exact frame grid, smooth signals at 60/100 Hz with jitter, reordering and dropouts, gaps, latency.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "pipeline/core/clock.h"
#include "pipeline/stream/resampler.h"

using namespace ego4o;
using namespace ego4o::stream;
using core::ImuLocation;

namespace {

constexpr double kPi = 3.14159265358979323846;

// A smooth ground-truth motion per sensor: acceleration and orientation as functions of time.
Vec3 true_acc(double t, int loc) {
  return {std::sin(2 * kPi * 0.7 * t + loc), 9.81 + 0.5 * std::cos(2 * kPi * 1.1 * t),
          0.3 * std::sin(2 * kPi * 0.4 * t)};
}
Quat true_q(double t, int loc) {
  const Vec3 rv(0.8 * std::sin(0.9 * t + loc), 0.5 * std::cos(0.7 * t), 0.3 * t);
  return core::axis_angle_to_quat(rv);
}

struct Arrival {
  ImuSample s;
  int64_t arrival_ns;
};

// Samples at `rate_hz` with timing jitter (true sampling instants, stamped exactly), random
// dropouts, and an arrival order with transport delay and occasional swaps (reordering).
std::vector<Arrival> make_stream(ImuLocation loc, double rate_hz, double t0_s, double t1_s, double jitter_s,
                                 double drop_prob, double swap_prob, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uj(-jitter_s, jitter_s), u01(0, 1), delay(0.001, 0.004);
  std::vector<Arrival> v;
  uint64_t seq = 0;
  for (double t = t0_s; t < t1_s; t += 1.0 / rate_hz) {
    const double ts = t + uj(rng);
    ++seq;
    if (u01(rng) < drop_prob) continue;
    ImuSample s;
    s.location = loc;
    s.sensor_id = 10 + core::index_of(loc);
    s.host_t_ns = core::s_to_ns(ts);
    s.device_t_ns = s.host_t_ns - 777;
    s.seq = seq;
    s.acc_mps2 = true_acc(ts, core::index_of(loc));
    s.q_world_sensor = true_q(ts, core::index_of(loc));
    s.gyro_radps = Vec3(0.1, 0.2, 0.3);
    v.push_back({s, s.host_t_ns + core::s_to_ns(delay(rng))});
  }
  std::sort(v.begin(), v.end(), [](const Arrival& a, const Arrival& b) { return a.arrival_ns < b.arrival_ns; });
  for (size_t i = 1; i < v.size(); ++i) {
    if (u01(rng) < swap_prob) std::swap(v[i - 1], v[i]);
  }
  return v;
}

std::vector<Arrival> merge(std::vector<std::vector<Arrival>> streams) {
  std::vector<Arrival> all;
  for (auto& s : streams) all.insert(all.end(), s.begin(), s.end());
  std::stable_sort(all.begin(), all.end(),
                   [](const Arrival& a, const Arrival& b) { return a.arrival_ns < b.arrival_ns; });
  return all;
}

// Live use: each sample is added when it arrives and poll() runs at that moment.
std::vector<ResampledFrame> run_live(Resampler& r, const std::vector<Arrival>& arrivals) {
  std::vector<ResampledFrame> out;
  for (const auto& a : arrivals) {
    r.poll(a.arrival_ns, out);
    r.add(a.s);
    r.poll(a.arrival_ns, out);
  }
  r.flush(out);
  return out;
}

// Adds n samples of one sensor at 0, period, 2 period, ... (seq 0, 1, ...); returns the last one.
ImuSample add_steady(Resampler& r, ImuLocation loc, int n, int64_t period_ns) {
  ImuSample s;
  s.location = loc;
  s.q_world_sensor = Quat::Identity();
  for (int i = 0; i < n; ++i) {
    s.host_t_ns = i * period_ns;
    s.seq = static_cast<uint64_t>(i);
    r.add(s);
  }
  return s;
}

}  // namespace

TEST_CASE("frame grid times are exact k / rate", "[resampler]") {
  Resampler r;
  CHECK(r.frame_time_ns(0) == 0);
  CHECK(r.frame_time_ns(1) == 33'333'333);
  CHECK(r.frame_time_ns(2) == 66'666'666);
  CHECK(r.frame_time_ns(3) == 100'000'000);
  CHECK(r.frame_time_ns(30) == 1'000'000'000);
  CHECK(r.frame_time_ns(-1) == -33'333'334);  // floor, also before the origin
  const int64_t big = 3'000'000'000LL;        // ~3.2 years of steady clock at 30 Hz: no overflow
  CHECK(r.frame_time_ns(big) == big / 30 * 1'000'000'000LL);
  for (int64_t k : std::vector<int64_t>{-61, -1, 0, 1, 2, 29, 31, 12345, big + 7}) {
    CHECK(r.frame_index_at_or_after(r.frame_time_ns(k)) == k);
    CHECK(r.frame_index_at_or_after(r.frame_time_ns(k) + 1) == k + 1);
    CHECK(r.frame_index_at_or_after(r.frame_time_ns(k) - 1) == k);
  }
  ResamplerConfig c;
  c.grid_origin_ns = 5;
  c.frame_rate_hz = 60;
  Resampler r60(c);
  CHECK(r60.frame_time_ns(60) == 1'000'000'005);
  c.frame_rate_hz = 0;
  CHECK_THROWS_AS(Resampler(c), std::invalid_argument);
}

TEST_CASE("smooth signals at 60 and 100 Hz with jitter, dropouts and reordering reproduce the 30 Hz values",
          "[resampler]") {
  ResamplerConfig cfg;
  Resampler r(cfg);
  auto arrivals = merge({
      make_stream(ImuLocation::H, 60.0, 0.0, 6.0, 0.002, 0.03, 0.05, 1),
      make_stream(ImuLocation::LW, 100.0, 0.0, 6.0, 0.003, 0.05, 0.10, 2),
      make_stream(ImuLocation::RP, 60.0, 0.01, 6.0, 0.004, 0.0, 0.0, 3),
  });
  const auto frames = run_live(r, arrivals);
  REQUIRE(frames.size() > 170);
  double max_acc_err = 0, max_rot_err_deg = 0;
  int checked = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    const auto& f = frames[i];
    if (i > 0) CHECK(f.index == frames[i - 1].index + 1);  // no gaps
    CHECK(f.t_ns == r.frame_time_ns(f.index));
    const double t = core::ns_to_s(f.t_ns);
    if (t < 0.05 || t > 5.9) continue;  // the ends have one-sided data
    for (ImuLocation loc : {ImuLocation::H, ImuLocation::LW, ImuLocation::RP}) {
      const auto& s = f.sensors[core::index_of(loc)];
      REQUIRE(s.present);
      CHECK(s.interpolated);
      CHECK(s.sensor_id == 10u + core::index_of(loc));
      max_acc_err = std::max(max_acc_err, (s.acc_mps2 - true_acc(t, core::index_of(loc))).norm());
      max_rot_err_deg =
          std::max(max_rot_err_deg, s.q_world_sensor->angularDistance(true_q(t, core::index_of(loc))) * 180 / kPi);
      ++checked;
    }
    CHECK_FALSE(f.sensors[core::index_of(ImuLocation::RW)].present);  // never seen
    CHECK(f.present_mask() == 0b10011u);
  }
  INFO("max acc error " << max_acc_err << " m/s², max rotation error " << max_rot_err_deg << " deg");
  CHECK(checked > 500);
  // Linear interpolation error bound h^2/8 * max|f''| ~ 3e-3 m/s² for 60 Hz; a dropped sample doubles h.
  // Measured: 0.0037 m/s² and 0.0065 deg.
  CHECK(max_acc_err < 0.01);
  CHECK(max_rot_err_deg < 0.05);
  CHECK(r.stats().sensors[core::index_of(ImuLocation::LW)].samples > 500);
  // Reordered samples that came in before their frame was emitted are used, not late.
  CHECK(r.stats().sensors[core::index_of(ImuLocation::LW)].late == 0);
}

TEST_CASE("a gap longer than stale_after_s marks the sensor absent for those frames", "[resampler]") {
  ResamplerConfig cfg;
  cfg.stale_after_s = 0.2;
  cfg.max_latency_s = 0.1;
  Resampler r(cfg);
  auto h = make_stream(ImuLocation::H, 60.0, 0.0, 5.0, 0.0, 0.0, 0.0, 4);
  // LP is silent from 2.0 s to 3.0 s.
  auto lp = make_stream(ImuLocation::LP, 60.0, 0.0, 5.0, 0.0, 0.0, 0.0, 5);
  std::erase_if(lp, [](const Arrival& a) { return a.s.host_t_ns > 2'000'000'000 && a.s.host_t_ns < 3'000'000'000; });
  auto frames = run_live(r, merge({h, lp}));
  int absent = 0, held = 0;
  int64_t last_lp_before_gap = 0, first_lp_after_gap = INT64_MAX;
  for (const auto& a : lp) {
    if (a.s.host_t_ns <= 2'000'000'000) last_lp_before_gap = std::max(last_lp_before_gap, a.s.host_t_ns);
    if (a.s.host_t_ns >= 3'000'000'000) first_lp_after_gap = std::min(first_lp_after_gap, a.s.host_t_ns);
  }
  for (const auto& f : frames) {
    const auto& s = f.sensors[core::index_of(ImuLocation::LP)];
    const double t = core::ns_to_s(f.t_ns);
    // The first frame may come before a sensor's first sample has (a sensor never seen is not waited for).
    if (t < 0.05) continue;
    CHECK(f.sensors[core::index_of(ImuLocation::H)].present);  // the other sensor is unaffected
    if (f.t_ns > last_lp_before_gap + core::s_to_ns(0.2) && f.t_ns < first_lp_after_gap) {
      CHECK_FALSE(s.present);
      CHECK(s.acc_mps2 == Vec3::Zero());
      ++absent;
    } else if (f.t_ns > first_lp_after_gap + 34'000'000 || f.t_ns <= last_lp_before_gap + core::s_to_ns(0.2)) {
      // (A stale sensor is not waited for, so the frame at its return may come before its first sample.)
      CHECK(s.present);
      if (f.t_ns > last_lp_before_gap && f.t_ns < first_lp_after_gap) {
        CHECK_FALSE(s.interpolated);  // never interpolated across a long gap: held
        ++held;
      }
    }
  }
  CHECK(absent >= 23);  // ~0.8 s of 30 Hz frames
  CHECK(held >= 5);
  CHECK(r.stats().sensors[core::index_of(ImuLocation::LP)].absent_frames >= 23);
}

TEST_CASE("a frame waits for a lagging sensor at most max_latency_s of the data clock", "[resampler]") {
  ResamplerConfig cfg;
  cfg.max_latency_s = 0.1;
  cfg.stale_after_s = 0.5;
  Resampler r(cfg);
  std::vector<ResampledFrame> out;
  auto sample = [](ImuLocation loc, int64_t t_ns) {
    ImuSample s;
    s.location = loc;
    s.host_t_ns = t_ns;
    s.seq = static_cast<uint64_t>(t_ns);
    s.q_world_sensor = Quat::Identity();
    return s;
  };
  const int64_t t1 = r.frame_time_ns(31);
  r.add(sample(ImuLocation::H, t1 - 5'000'000));
  r.add(sample(ImuLocation::LW, t1 - 4'000'000));
  CHECK(*r.next_frame_index() == 31);
  // Both sensors move past frame 31: it is decided at once, long before any deadline.
  r.add(sample(ImuLocation::H, t1 + 5'000'000));
  r.add(sample(ImuLocation::LW, t1 + 6'000'000));
  CHECK(r.poll(t1 + 6'000'000, out) == 1);
  CHECK(r.stats().frames_on_deadline == 0);
  // LW goes silent; H goes on at 100 Hz. Frame 32 waits for LW until H's samples pass its deadline.
  const int64_t t2 = r.frame_time_ns(32);
  for (int64_t t = t1 + 15'000'000; t < t2 + 100'000'000; t += 10'000'000) r.add(sample(ImuLocation::H, t));
  CHECK(r.poll(t2 + 99'000'000, out) == 0);
  r.add(sample(ImuLocation::H, t2 + 100'000'000));
  CHECK(r.poll(t2 + 100'000'000, out) == 1);
  CHECK(r.stats().frames_on_deadline == 1);
  const auto& lw = out.back().sensors[core::index_of(ImuLocation::LW)];
  CHECK(lw.present);  // held, not yet stale
  CHECK_FALSE(lw.interpolated);
  CHECK(lw.newest_t_ns == t1 + 6'000'000);
  CHECK(out.back().sensors[core::index_of(ImuLocation::H)].interpolated);
}

TEST_CASE("when every sensor stops, the wall clock releases frames after max_latency + stale_after", "[resampler]") {
  ResamplerConfig cfg;
  cfg.max_latency_s = 0.1;
  cfg.stale_after_s = 0.5;
  Resampler r(cfg);
  std::vector<ResampledFrame> out;
  ImuSample s;
  s.location = ImuLocation::RW;
  s.q_world_sensor = Quat::Identity();
  for (int i = 0; i <= 30; ++i) {
    s.host_t_ns = 1'000'000'000 + i * 10'000'000LL;
    s.seq = i;
    r.add(s);
  }
  r.poll(1'300'000'000, out);
  const int64_t k = *r.next_frame_index();  // the first frame after the last sample (1.3 s)
  const int64_t t = r.frame_time_ns(k);
  CHECK(t > 1'300'000'000);
  out.clear();
  CHECK(r.poll(t + 599'000'000, out) == 0);
  CHECK(r.poll(t + 600'000'000, out) == 1);
  CHECK(out[0].sensors[core::index_of(ImuLocation::RW)].present);  // 33 ms after the last sample: held
  out.clear();
  r.poll(t + 2'000'000'000, out);
  REQUIRE(out.size() > 30);
  CHECK(out.back().t_ns <= t + 2'000'000'000 - 600'000'000);  // never ahead of the wall clock
  CHECK(out.back().present_mask() == 0);
  CHECK(r.stats().frames_on_silence == 1 + out.size());
}

TEST_CASE("frames depend on the order of samples only, not on batching or poll timing", "[resampler]") {
  auto arrivals = merge({
      make_stream(ImuLocation::H, 60.0, 0.0, 3.0, 0.003, 0.05, 0.1, 7),
      make_stream(ImuLocation::RW, 100.0, 0.0, 3.0, 0.002, 0.05, 0.1, 8),
  });
  // A third sensor that dies at 1.5 s, so that deadlines and staleness are exercised too.
  auto lp = make_stream(ImuLocation::LP, 60.0, 0.0, 1.5, 0.002, 0.0, 0.0, 9);
  arrivals = merge({arrivals, lp});
  ResamplerConfig cfg;
  cfg.max_backlog_frames = 1000;
  Resampler live(cfg), late(cfg), once(cfg);
  const auto a = run_live(live, arrivals);
  std::vector<ResampledFrame> b, c;
  for (size_t i = 0; i < arrivals.size(); ++i) {
    late.add(arrivals[i].s);
    if (i % 40 == 39) late.poll(arrivals[i].arrival_ns + 200'000'000, b);  // far behind, in bursts
    once.add(arrivals[i].s);
  }
  late.flush(b);
  once.flush(c);
  REQUIRE(a.size() == b.size());
  REQUIRE(a.size() == c.size());
  int deadline_frames_checked = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i].index == b[i].index);
    CHECK(a[i].index == c[i].index);
    for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
      CHECK(a[i].sensors[loc].present == b[i].sensors[loc].present);
      CHECK(a[i].sensors[loc].present == c[i].sensors[loc].present);
      CHECK(a[i].sensors[loc].acc_mps2 == b[i].sensors[loc].acc_mps2);
      CHECK(a[i].sensors[loc].acc_mps2 == c[i].sensors[loc].acc_mps2);
    }
    if (a[i].sensors[core::index_of(ImuLocation::LP)].present && !a[i].sensors[3].interpolated) {
      ++deadline_frames_checked;
    }
  }
  CHECK(deadline_frames_checked > 3);  // frames held after LP stopped, decided by the deadline
  CHECK(live.stats().frames_on_deadline > 3);
}

TEST_CASE("late, duplicate and backlog samples are counted", "[resampler]") {
  ResamplerConfig cfg;
  cfg.max_backlog_frames = 10;
  Resampler r(cfg);
  std::vector<ResampledFrame> out;
  ImuSample s = add_steady(r, ImuLocation::RP, 60, 16'666'667LL);
  r.add(s);  // the same sample again
  CHECK(r.stats().sensors[4].duplicates == 1);
  r.poll(s.host_t_ns, out);
  CHECK(out.size() == 30);    // frames 0..29 (0.967 s) are at or before the last sample (0.983 s)
  s.host_t_ns = 100'000'000;  // older than frames already emitted
  s.seq = 1000;
  r.add(s);
  CHECK(r.stats().sensors[4].late == 1);
  // The caller stalls for 10 s: only the last max_backlog_frames are produced.
  out.clear();
  r.poll(s.host_t_ns + 10'000'000'000LL, out);
  REQUIRE(out.size() == 10);
  CHECK(out.front().index == out.back().index - 9);
  CHECK(r.stats().frames_skipped == static_cast<uint64_t>(out.front().index - 30));
  CHECK(r.stats().frames_skipped > 200);
}

TEST_CASE("a stamp beyond the grid's range is dropped and counted, and a flush after a jump stays bounded",
          "[resampler]") {
  ResamplerConfig cfg;
  cfg.max_backlog_frames = 10;
  Resampler r(cfg);
  std::vector<ResampledFrame> out;
  ImuSample s = add_steady(r, ImuLocation::H, 20, 10'000'000LL);
  // A replayed file whose last stamp is INT64_MAX: every frame up to it would be one allocation more.
  s.host_t_ns = std::numeric_limits<int64_t>::max();
  s.seq = 20;
  r.add(s);
  CHECK(r.stats().sensors[0].invalid == 1);
  CHECK(r.stats().sensors[0].samples == 20);
  CHECK(Resampler::time_in_range(Resampler::kMaxAbsTimeNs));
  CHECK_FALSE(Resampler::time_in_range(-Resampler::kMaxAbsTimeNs - 1));
  // The last valid stamp an hour later: the end of the stream emits the last max_backlog_frames only.
  s.host_t_ns = 3600LL * core::kNsPerSecond;
  s.seq = 21;
  r.add(s);
  r.flush(out);
  REQUIRE_FALSE(out.empty());
  CHECK(out.back().t_ns == s.host_t_ns);
  // The 6 frames the first 0.19 s decided, the last max_backlog_frames whose deadline the jump passed,
  // and the 3 after them up to the new sample.
  CHECK(out.size() <= 6 + 10 + 3);
  CHECK(r.stats().frames_skipped > 100'000);
  for (size_t i = 1; i < out.size(); ++i) CHECK(out[i].index > out[i - 1].index);
}
