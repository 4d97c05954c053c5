// Time base of ego4o: steady-clock nanoseconds and device-tick unwrapping.
#include "pipeline/core/clock.h"

#include <chrono>
#include <stdexcept>

namespace ego4o::core {

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

TickUnwrapper::TickUnwrapper(int bits, double tick_hz) {
  if (bits < 2 || bits > 62) throw std::invalid_argument("TickUnwrapper: bits must be in [2, 62]");
  if (!(tick_hz > 0)) throw std::invalid_argument("TickUnwrapper: tick_hz must be > 0");
  range_ = uint64_t{1} << bits;
  mask_ = range_ - 1;
  ns_per_tick_ = 1e9 / tick_hz;
}

int64_t TickUnwrapper::to_ns(int64_t rollovers, uint64_t ticks) const {
  const int64_t abs_ticks =
      rollovers * static_cast<int64_t>(range_) + static_cast<int64_t>(ticks) - static_cast<int64_t>(*first_);
  return static_cast<int64_t>(static_cast<double>(abs_ticks) * ns_per_tick_);
}

void TickUnwrapper::reset() {
  first_.reset();
  last_ = 0;
  rollovers_ = 0;
}

TickUnwrapper::Result TickUnwrapper::unwrap(uint64_t ticks) {
  ticks &= mask_;
  Result r;
  if (!first_) {
    first_ = ticks;
    last_ = ticks;
    return r;
  }
  if (ticks < last_) {
    if (last_ - ticks > range_ / 2) {
      ++rollovers_;
    } else {
      r.out_of_order = true;
    }
  } else if (ticks - last_ > range_ / 2 && rollovers_ > 0) {
    // A late sample from before the most recent rollover.
    r.out_of_order = true;
    r.t_ns = to_ns(rollovers_ - 1, ticks);
    return r;
  }
  if (!r.out_of_order) last_ = ticks;
  r.t_ns = to_ns(rollovers_, ticks);
  return r;
}

int64_t DeviceClockMapper::to_host_ns(int64_t device_ns, int64_t host_arrival_ns) {
  const int64_t offset = host_arrival_ns - device_ns;
  if (!have_ || offset < offset_ns_ || host_arrival_ns - offset_set_at_ns_ > window_ns_) {
    offset_ns_ = offset;
    offset_set_at_ns_ = host_arrival_ns;
    have_ = true;
  }
  return device_ns + offset_ns_;
}

}  // namespace ego4o::core
