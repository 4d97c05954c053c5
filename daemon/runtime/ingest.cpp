// IngestSink: arrival-ordered items in per-sensor rings, drop-oldest (live) or waiting for room (lossless).
#include "daemon/runtime/ingest.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <iterator>

#include "pipeline/stream/resampler.h"

namespace ego4o::runtime {

IngestSink::IngestSink(size_t ring_capacity, bool lossless, size_t camera_capacity, size_t event_capacity)
    : lossless_(lossless), camera_(camera_capacity), events_(event_capacity) {
  for (auto& r : imu_) r = std::make_unique<stream::DropOldestRing<IngestItem>>(ring_capacity);
}

void IngestSink::signal() {
  {
    std::lock_guard lock(mu_);
    signalled_ = true;
  }
  data_cv_.notify_one();
}

template <typename Ring>
void IngestSink::push_into(Ring& ring, IngestItem item) {
  if (!lossless_) {
    item.order = order_.fetch_add(1, std::memory_order_relaxed);
    ring.push(std::move(item));
    signal();
    return;
  }
  // Producers hold mu_ from the room check to the push: only the pipeline's drain (which never takes
  // mu_ to pop) can change the ring meanwhile, and it only makes room.
  std::unique_lock lock(mu_);
  if (ring.size() >= ring.capacity()) {
    waits_.fetch_add(1, std::memory_order_relaxed);
    signalled_ = true;  // make sure the pipeline is awake to drain
    data_cv_.notify_one();
    room_cv_.wait(lock, [&] { return released_ || ring.size() < ring.capacity(); });
  }
  item.order = order_.fetch_add(1, std::memory_order_relaxed);
  ring.push(std::move(item));
  signalled_ = true;
  lock.unlock();
  data_cv_.notify_one();
}

namespace {

// Far beyond any wearable sensor's range (the widest MEMS accelerometers stop at 400 g, gyros at
// 4000 deg/s = 70 rad/s), but small enough that interpolating two of them cannot overflow.
constexpr double kMaxAccMps2 = 1e4;
constexpr double kMaxGyroRadps = 1e3;

bool in_range(const stream::Vec3& v, double bound) { return v.allFinite() && v.cwiseAbs().maxCoeff() <= bound; }

// What push_imu accepts (see the class comment); the bound on |q| leaves room for float rounding
// and drivers that normalise lazily, while a zero or garbage quaternion fails.
bool valid_sample(const stream::ImuSample& s) {
  const int loc = core::index_of(s.location);
  if (loc < 0 || loc >= core::kNumImuLocations) return false;
  if (!stream::Resampler::time_in_range(s.host_t_ns)) return false;
  if (!in_range(s.acc_mps2, kMaxAccMps2)) return false;
  if (s.gyro_radps && !in_range(*s.gyro_radps, kMaxGyroRadps)) return false;
  if (s.q_world_sensor) {
    const double n = s.q_world_sensor->norm();
    if (!std::isfinite(n) || n < 0.9 || n > 1.1) return false;
  }
  return true;
}

}  // namespace

void IngestSink::push_imu(const stream::ImuSample& s) {
  if (!valid_sample(s)) {
    if (invalid_.fetch_add(1, std::memory_order_relaxed) == 0) {
      spdlog::warn(
          "sensor {} (location index {}): refused a sample with a non-finite or out-of-range value or "
          "stamp, a non-unit orientation or an unknown location; further ones are only counted "
          "(invalid_sample)",
          s.sensor_id, static_cast<int>(core::index_of(s.location)));
    }
    return;
  }
  push_into(*imu_[core::index_of(s.location)], IngestItem{0, s.host_t_ns, s});
}

void IngestSink::push_frame(const stream::CameraFrame& f) {
  stream::CameraFrame meta = f;
  meta.pixels = {};  // only the metadata goes on (see the class comment)
  push_into(camera_, IngestItem{0, f.host_t_ns, std::move(meta)});
}

void IngestSink::push_event(const drivers::DriverEvent& e) { push_into(events_, IngestItem{0, e.host_t_ns, e}); }

void IngestSink::wait(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  data_cv_.wait_for(lock, timeout, [&] { return signalled_; });
  signalled_ = false;
}

size_t IngestSink::drain(std::vector<IngestItem>& out) {
  size_t n = 0;
  for (auto& r : imu_) n += r->drain(out);
  n += camera_.drain(out);
  n += events_.drain(out);
  if (lossless_ && n > 0) {
    std::lock_guard lock(mu_);  // pairs with the waiters' predicate check
    room_cv_.notify_all();
  }
  return n;
}

void IngestSink::wake() { signal(); }

void IngestSink::release() {
  {
    std::lock_guard lock(mu_);
    released_ = true;
  }
  room_cv_.notify_all();
}

IngestCounters IngestSink::counters() const {
  IngestCounters c;
  for (int i = 0; i < core::kNumImuLocations; ++i) c.imu[i] = imu_[i]->counters();
  c.camera = camera_.counters();
  c.events = events_.counters();
  c.waits = waits_.load(std::memory_order_relaxed);
  c.invalid = invalid_.load(std::memory_order_relaxed);
  return c;
}

void ArrivalOrder::order(std::vector<IngestItem>& batch, bool last) {
  if (!held_.empty()) {
    batch.insert(batch.end(), std::make_move_iterator(held_.begin()), std::make_move_iterator(held_.end()));
    held_.clear();
  }
  std::sort(batch.begin(), batch.end(), [](const IngestItem& a, const IngestItem& b) { return a.order < b.order; });
  size_t n = 0;
  while (n < batch.size() && batch[n].order == next_) {
    ++n;
    ++next_;
  }
  if (last) {
    if (!batch.empty()) next_ = std::max(next_, batch.back().order + 1);
  } else if (n < batch.size()) {
    held_.assign(std::make_move_iterator(batch.begin() + static_cast<std::ptrdiff_t>(n)),
                 std::make_move_iterator(batch.end()));
    batch.resize(n);
  }
}

}  // namespace ego4o::runtime
