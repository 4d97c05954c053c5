// Time base of ego4o: int64 nanoseconds of std::chrono::steady_clock, and device-tick conversion.
#pragma once

#include <cstdint>
#include <optional>

namespace ego4o::core {

// Nanoseconds since an unspecified epoch of std::chrono::steady_clock (conventions.md: "t_ns").
int64_t now_ns();

constexpr int64_t kNsPerSecond = 1'000'000'000;

constexpr double ns_to_s(int64_t t_ns) { return static_cast<double>(t_ns) * 1e-9; }
constexpr int64_t s_to_ns(double t_s) { return static_cast<int64_t>(t_s * 1e9 + (t_s >= 0 ? 0.5 : -0.5)); }

// Converts a device's free-running tick counter of `bits` width at `tick_hz` into a monotonic
// nanosecond time line, unwrapping rollovers. A device clock is converted once, at the driver.
// A backwards step of more than half the counter range counts as a rollover; a smaller one is
// a reordered or repeated sample and is reported as such (the caller counts it).
class TickUnwrapper {
 public:
  TickUnwrapper(int bits, double tick_hz);  // bits in [2, 62]

  struct Result {
    int64_t t_ns = 0;  // device time, ns since the first tick seen
    bool out_of_order = false;
  };
  Result unwrap(uint64_t ticks);

  int64_t rollovers() const { return rollovers_; }
  void reset();

 private:
  int64_t to_ns(int64_t rollovers, uint64_t ticks) const;

  uint64_t mask_;
  uint64_t range_;
  double ns_per_tick_;
  std::optional<uint64_t> first_;
  uint64_t last_ = 0;
  int64_t rollovers_ = 0;
};

// Maps a device time line onto the host steady clock with a running minimum of the offset
// (host - device): transport delay only ever adds, so the minimum tracks the true offset.
// `window_ns` bounds how long an old minimum is trusted, so clock drift is followed.
class DeviceClockMapper {
 public:
  explicit DeviceClockMapper(int64_t window_ns = 10 * kNsPerSecond) : window_ns_(window_ns) {}
  int64_t to_host_ns(int64_t device_ns, int64_t host_arrival_ns);

 private:
  int64_t window_ns_;
  bool have_ = false;
  int64_t offset_ns_ = 0;
  int64_t offset_set_at_ns_ = 0;
};

}  // namespace ego4o::core
