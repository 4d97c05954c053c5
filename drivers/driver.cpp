// Clocks and the pacer shared by every driver (driver.h).
#include "drivers/driver.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <condition_variable>
#include <mutex>

#include "pipeline/core/clock.h"

namespace ego4o::drivers {

int64_t SteadyClock::now_ns() const { return core::now_ns(); }

bool SteadyClock::sleep_until(int64_t t_ns, std::stop_token stop) {
  if (stop.stop_requested()) return false;
  if (core::now_ns() >= t_ns) return true;
  // core::now_ns() is steady_clock's epoch in ns, so t_ns is a steady_clock time point.
  const std::chrono::steady_clock::time_point deadline{std::chrono::nanoseconds(t_ns)};
  std::mutex m;
  std::condition_variable_any cv;  // woken by the stop token's callback
  std::unique_lock lock(m);
  cv.wait_until(lock, stop, deadline, [] { return false; });
  return !stop.stop_requested();
}

bool VirtualClock::sleep_until(int64_t t_ns, std::stop_token stop) {
  advance_to(t_ns);
  return !stop.stop_requested();
}

void VirtualClock::advance_to(int64_t t_ns) {
  int64_t cur = t_ns_.load(std::memory_order_acquire);
  while (cur < t_ns && !t_ns_.compare_exchange_weak(cur, t_ns, std::memory_order_acq_rel)) {
  }
}

std::unique_ptr<Clock> make_clock(double speed) {
  if (speed > 0) return std::make_unique<SteadyClock>();
  return std::make_unique<VirtualClock>(core::now_ns());
}

core::ConfigReader options_reader(const DriverOptions& opt) {
  YAML::Node node = opt.options;
  if (!node || node.IsNull()) node = YAML::Node(YAML::NodeType::Map);
  return core::ConfigReader(node, opt.source_file.empty() ? "<string>" : opt.source_file, opt.key_path);
}

bool run_driver_thread(const std::string& source, SampleSink& sink, const std::function<void()>& body) noexcept {
  try {
    body();
    return true;
  } catch (const std::exception& e) {
    spdlog::error("{}: driver thread failed: {}", source, e.what());
    try {
      DriverEvent ev;
      ev.type = DriverEventType::kError;
      ev.source = source;
      ev.kind = "thread_failed";
      ev.text = source + ": driver thread failed: " + e.what();
      sink.push_event(ev);
    } catch (...) {  // the sink itself failing (out of memory): the log line above is all we can do
    }
  } catch (...) {
    spdlog::error("{}: driver thread failed with a non-standard exception", source);
  }
  return false;
}

bool Pacer::wait(int64_t stream_t_ns, std::stop_token stop) {
  if (stop.stop_requested()) return false;
  if (!started_) {
    started_ = true;
    stream_start_ns_ = stream_t_ns;
    clock_start_ns_ = clock_.now_ns();
  }
  if (speed_ <= 0) {
    // As fast as possible, never sleeping whatever the clock; a virtual clock still follows the
    // stream so that its now_ns() means something.
    if (auto* v = dynamic_cast<VirtualClock*>(&clock_))
      v->advance_to(clock_start_ns_ + (stream_t_ns - stream_start_ns_));
    return true;
  }
  const double dt_ns = static_cast<double>(stream_t_ns - stream_start_ns_) / speed_;
  return clock_.sleep_until(clock_start_ns_ + static_cast<int64_t>(dt_ns), stop);
}

}  // namespace ego4o::drivers
