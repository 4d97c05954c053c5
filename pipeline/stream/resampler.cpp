// Resampler: per-sensor sorted sample buffers, interpolation at grid times, emission by data or deadline.
#include "pipeline/stream/resampler.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "pipeline/core/clock.h"

namespace ego4o::stream {

namespace {

int64_t floor_div(int64_t a, int64_t b) {
  int64_t q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

Vec3 lerp(const Vec3& a, const Vec3& b, double u) { return a + (b - a) * u; }

}  // namespace

void ResamplerConfig::validate() const {
  auto fail = [](const std::string& field, const std::string& what) {
    throw std::invalid_argument("ResamplerConfig." + field + ": " + what);
  };
  if (frame_rate_hz < 1 || frame_rate_hz > 1000) fail("frame_rate_hz", "must be in [1, 1000]");
  if (!(max_latency_s >= 0.0 && max_latency_s <= 10.0)) fail("max_latency_s", "must be in [0, 10]");
  if (!(stale_after_s > 0.0 && stale_after_s <= 60.0)) fail("stale_after_s", "must be in (0, 60]");
  if (max_backlog_frames < 1) fail("max_backlog_frames", "must be >= 1");
  if (max_samples_per_sensor < 2) fail("max_samples_per_sensor", "must be >= 2");
}

core::ImuMask ResampledFrame::present_mask() const {
  core::ImuMask m = 0;
  for (int i = 0; i < core::kNumImuLocations; ++i) {
    if (sensors[i].present) m |= 1u << i;
  }
  return m;
}

int64_t ResampledFrame::newest_sample_t_ns() const {
  int64_t t = 0;
  for (const auto& s : sensors) {
    if (s.present && (t == 0 || s.newest_t_ns > t)) t = s.newest_t_ns;
  }
  return t;
}

Resampler::Resampler(ResamplerConfig cfg)
    : cfg_(cfg), max_latency_ns_(core::s_to_ns(cfg.max_latency_s)), stale_ns_(core::s_to_ns(cfg.stale_after_s)) {
  cfg_.validate();
}

// Exact: t = origin + floor(k * 1e9 / rate), computed as whole seconds plus a remainder so that
// no product overflows for any steady-clock time.
int64_t Resampler::frame_time_ns(int64_t k) const {
  const int64_t rate = cfg_.frame_rate_hz;
  const int64_t q = floor_div(k, rate);
  const int64_t r = k - q * rate;  // [0, rate)
  return cfg_.grid_origin_ns + q * core::kNsPerSecond + (r * core::kNsPerSecond) / rate;
}

int64_t Resampler::frame_index_at_or_after(int64_t t_ns) const {
  const int64_t rate = cfg_.frame_rate_hz;
  const int64_t d = t_ns - cfg_.grid_origin_ns;
  const int64_t q = floor_div(d, core::kNsPerSecond);
  const int64_t r = d - q * core::kNsPerSecond;  // [0, 1e9)
  // Smallest j with floor(j * 1e9 / rate) >= r, i.e. j >= r * rate / 1e9.
  const int64_t j = (r * rate + core::kNsPerSecond - 1) / core::kNsPerSecond;
  return q * rate + j;
}

void Resampler::add(const ImuSample& s) {
  const int loc = core::index_of(s.location);
  if (loc < 0 || loc >= core::kNumImuLocations) return;  // drivers validate; never index out of range
  auto& st = stats_.sensors[loc];
  if (!time_in_range(s.host_t_ns)) {
    ++st.invalid;
    return;
  }
  advance();  // frames the data already decides are fixed before this sample can touch them
  auto& b = buf_[loc];
  // Sorted insert: nearly always an append; reordered samples go to their place.
  auto it =
      std::upper_bound(b.begin(), b.end(), s.host_t_ns, [](int64_t t, const ImuSample& x) { return t < x.host_t_ns; });
  for (auto d = it; d != b.begin();) {
    --d;
    if (d->host_t_ns != s.host_t_ns) break;
    if (d->seq == s.seq) {
      ++st.duplicates;
      return;
    }
  }
  if (last_emitted_t_ns_ && s.host_t_ns < *last_emitted_t_ns_) ++st.late;
  b.insert(it, s);
  ++st.samples;
  st.last_host_t_ns = std::max(st.last_host_t_ns, s.host_t_ns);
  while (b.size() > cfg_.max_samples_per_sensor) {
    b.pop_front();
    ++st.overflow;
  }
  if (!newest_t_ns_ || s.host_t_ns > *newest_t_ns_) newest_t_ns_ = s.host_t_ns;
  if (!next_k_) next_k_ = frame_index_at_or_after(s.host_t_ns);
}

// A sensor is decided at t when a usable sample at or after t is in (interpolation has both
// sides), or when its newest sample before t is stale (waiting cannot make it present).
bool Resampler::decided(int loc, int64_t t_ns) const {
  const auto& b = buf_[loc];
  const int64_t horizon = t_ns + max_latency_ns_;
  // Newest sample within the horizon.
  auto it =
      std::upper_bound(b.begin(), b.end(), horizon, [](int64_t t, const ImuSample& x) { return t < x.host_t_ns; });
  if (it == b.begin()) return true;  // nothing usable: absent
  const int64_t newest = std::prev(it)->host_t_ns;
  if (newest >= t_ns) return true;
  return t_ns - newest > stale_ns_;
}

SensorFrame Resampler::value_at(int loc, int64_t t_ns) const {
  SensorFrame f;
  const auto& b = buf_[loc];
  // a = newest sample at or before t; b = oldest after t, if within the horizon.
  auto after =
      std::upper_bound(b.begin(), b.end(), t_ns, [](int64_t t, const ImuSample& x) { return t < x.host_t_ns; });
  if (after == b.begin()) return f;
  const ImuSample& a = *std::prev(after);
  if (t_ns - a.host_t_ns > stale_ns_) return f;
  f.present = true;
  f.sensor_id = a.sensor_id;
  f.newest_t_ns = a.host_t_ns;
  const bool have_b =
      after != b.end() && after->host_t_ns <= t_ns + max_latency_ns_ && after->host_t_ns - a.host_t_ns <= stale_ns_;
  if (a.host_t_ns == t_ns || !have_b) {
    f.interpolated = a.host_t_ns == t_ns;
    f.acc_mps2 = a.acc_mps2;
    f.acc_includes_gravity = a.acc_includes_gravity;
    f.q_world_sensor = a.q_world_sensor;
    f.gyro_radps = a.gyro_radps;
    return f;
  }
  const ImuSample& c = *after;
  const double u = static_cast<double>(t_ns - a.host_t_ns) / static_cast<double>(c.host_t_ns - a.host_t_ns);
  const ImuSample& nearer = u <= 0.5 ? a : c;
  f.interpolated = true;
  f.sensor_id = nearer.sensor_id;
  f.newest_t_ns = c.host_t_ns;
  // The two acceleration forms are never mixed: a sample pair that disagrees takes the nearer one.
  if (a.acc_includes_gravity == c.acc_includes_gravity) {
    f.acc_mps2 = lerp(a.acc_mps2, c.acc_mps2, u);
    f.acc_includes_gravity = a.acc_includes_gravity;
  } else {
    f.acc_mps2 = nearer.acc_mps2;
    f.acc_includes_gravity = nearer.acc_includes_gravity;
  }
  if (a.q_world_sensor && c.q_world_sensor) {
    f.q_world_sensor = core::slerp(*a.q_world_sensor, *c.q_world_sensor, u);
  } else {
    f.q_world_sensor = a.q_world_sensor ? a.q_world_sensor : c.q_world_sensor;
  }
  if (a.gyro_radps && c.gyro_radps) {
    f.gyro_radps = lerp(*a.gyro_radps, *c.gyro_radps, u);
  } else {
    f.gyro_radps = a.gyro_radps ? a.gyro_radps : c.gyro_radps;
  }
  return f;
}

void Resampler::emit(int64_t k, Why why) {
  ResampledFrame fr;
  fr.index = k;
  fr.t_ns = frame_time_ns(k);
  for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
    fr.sensors[loc] = value_at(loc, fr.t_ns);
    auto& st = stats_.sensors[loc];
    if (!fr.sensors[loc].present) {
      ++st.absent_frames;
    } else {
      ++st.present_frames;
      if (!fr.sensors[loc].interpolated) ++st.held_frames;
    }
  }
  ++stats_.frames;
  if (why == Why::kDeadline) ++stats_.frames_on_deadline;
  if (why == Why::kSilence) ++stats_.frames_on_silence;
  last_emitted_t_ns_ = fr.t_ns;
  ready_.push_back(std::move(fr));
  next_k_ = k + 1;
  // Keep only what later frames can use: the newest sample at or before the next frame time, and after.
  const int64_t t_next = frame_time_ns(k + 1);
  for (auto& b : buf_) {
    while (b.size() >= 2 && b[1].host_t_ns <= t_next) b.pop_front();
  }
}

void Resampler::skip_backlog(int64_t due_k) {
  if (due_k - *next_k_ + 1 > cfg_.max_backlog_frames) {
    const int64_t first = due_k - cfg_.max_backlog_frames + 1;
    stats_.frames_skipped += static_cast<uint64_t>(first - *next_k_);
    next_k_ = first;
  }
}

void Resampler::advance() {
  if (!next_k_ || !newest_t_ns_) return;
  const int64_t T = *newest_t_ns_;
  // The newest frame whose deadline the data clock has passed.
  skip_backlog(frame_index_at_or_after(T - max_latency_ns_ + 1) - 1);
  for (;;) {
    const int64_t k = *next_k_;
    const int64_t t = frame_time_ns(k);
    if (t > T) break;  // no sample is at or after it yet
    bool all = true;
    for (int loc = 0; loc < core::kNumImuLocations && all; ++loc) all = decided(loc, t);
    if (all) {
      emit(k, Why::kData);
    } else if (T >= t + max_latency_ns_) {
      emit(k, Why::kDeadline);
    } else {
      break;
    }
  }
}

size_t Resampler::poll(int64_t now_ns, std::vector<ResampledFrame>& out) {
  advance();
  if (next_k_) {
    const int64_t wait_ns = max_latency_ns_ + stale_ns_;
    skip_backlog(frame_index_at_or_after(now_ns - wait_ns + 1) - 1);
    while (now_ns >= frame_time_ns(*next_k_) + wait_ns) emit(*next_k_, Why::kSilence);
  }
  const size_t n = ready_.size();
  for (auto& f : ready_) out.push_back(std::move(f));
  ready_.clear();
  return n;
}

size_t Resampler::flush(std::vector<ResampledFrame>& out) {
  advance();
  if (next_k_ && newest_t_ns_) {
    const int64_t last_k = frame_index_at_or_after(*newest_t_ns_ + 1) - 1;  // newest frame at or before it
    skip_backlog(last_k);
    while (*next_k_ <= last_k) emit(*next_k_, Why::kFlush);
  }
  const size_t n = ready_.size();
  for (auto& f : ready_) out.push_back(std::move(f));
  ready_.clear();
  return n;
}

void Resampler::reset() {
  for (auto& b : buf_) b.clear();
  next_k_.reset();
  newest_t_ns_.reset();
  last_emitted_t_ns_.reset();
  ready_.clear();
}

}  // namespace ego4o::stream
