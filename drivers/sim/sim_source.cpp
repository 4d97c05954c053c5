// The `sim` ImuSource: one reader thread that plays the Wearer's ticks at the device rate on a Clock.
#include <spdlog/spdlog.h>

#include <atomic>
#include <thread>

#include "drivers/sim/motion_source.h"
#include "drivers/sim/sim.h"
#include "drivers/sim/wearer.h"
#include "pipeline/core/config.h"

namespace ego4o::drivers::sim {

namespace {

class SimSource final : public ImuSource {
 public:
  SimSource(const SimConfig& cfg, Clock* clock) : cfg_(cfg), wearer_(cfg, load_sim_motion(cfg.motion, cfg.motion_fps)) {
    if (clock) {
      clock_ = clock;
    } else {
      owned_clock_ = make_clock(cfg.speed);
      clock_ = owned_clock_.get();
    }
  }
  ~SimSource() override { stop(); }

  std::string name() const override { return "sim"; }
  std::vector<ImuSensorInfo> sensors() const override { return wearer_.sensors(); }

  void start(SampleSink& sink) override {
    if (thread_.joinable() || started_) throw std::logic_error("sim: start() called twice");
    started_ = true;
    spdlog::info("sim: {} sensor(s) at {} Hz, motion {} ({} ticks per pass), speed {}", cfg_.locations.size(),
                 cfg_.rate_hz, cfg_.motion, wearer_.clip_ticks(), cfg_.speed);
    thread_ = std::jthread([this, &sink](std::stop_token stop) {
      if (!run_driver_thread(name(), sink, [&] { run(stop, sink); })) finished_.store(true, std::memory_order_release);
    });
  }

  void stop() override {
    if (thread_.joinable()) {
      thread_.request_stop();
      thread_.join();
    }
  }

  bool finished() const override { return finished_.load(std::memory_order_acquire); }
  DriverStats stats() const override { return stats_.snapshot(); }
  bool live_stamps() const override { return cfg_.speed == 1.0 && clock_->is_host_clock(); }

 private:
  void run(std::stop_token stop, SampleSink& sink) {
    // Live, tick k is delivered at t0 + its stream time; its stamp error goes either way, and a real host
    // stamp is never later than the sample's arrival, so the stamps are shifted back by the largest
    // error (a transport delay). Without it a stamp in the future reads as a negative latency.
    const int64_t t0_ns = clock_->now_ns() - (live_stamps() ? wearer_.max_stamp_error_ns() : 0);
    Pacer pacer(*clock_, cfg_.speed);
    const int64_t total = wearer_.total_ticks();
    TickOutput out;
    for (int64_t k = 0; total < 0 || k < total; ++k) {
      const int64_t t_ns = wearer_.tick_time_ns(k);
      if (!pacer.wait(t_ns, stop)) return;  // stopped: not an end of stream
      out.clear();
      wearer_.tick(k, t0_ns, name(), out);
      for (const auto& e : out.events) sink.push_event(e);
      for (const auto& s : out.samples) sink.push_imu(s);
      stats_.samples.fetch_add(out.samples.size(), std::memory_order_relaxed);
      stats_.drops.fetch_add(out.drops, std::memory_order_relaxed);
      stats_.disconnects.fetch_add(out.disconnects, std::memory_order_relaxed);
      stats_.reconnects.fetch_add(out.reconnects, std::memory_order_relaxed);
    }
    DriverEvent e;
    e.type = DriverEventType::kEndOfStream;
    e.source = name();
    e.host_t_ns = t0_ns + wearer_.tick_time_ns(total);
    e.text = "sim: end of the configured run";
    sink.push_event(e);
    finished_.store(true, std::memory_order_release);
  }

  SimConfig cfg_;
  Wearer wearer_;  // owned by the reader thread once started
  std::unique_ptr<Clock> owned_clock_;
  Clock* clock_ = nullptr;
  AtomicDriverStats stats_;
  std::atomic<bool> finished_{false};
  bool started_ = false;
  std::jthread thread_;  // last: joined before the members it uses go
};

}  // namespace

std::unique_ptr<ImuSource> make_sim_source(const SimConfig& cfg, Clock* clock) {
  return std::make_unique<SimSource>(cfg, clock);
}

std::unique_ptr<ImuSource> make_sim_source(const DriverOptions& opt) {
  const SimConfig cfg = load_sim_config(opt);
  try {
    return make_sim_source(cfg, opt.clock);
  } catch (const core::ConfigError&) {
    throw;
  } catch (const std::exception& e) {
    // The motion is the part read from outside (a builtin name or a mocap file): name its key.
    options_reader(opt).fail("motion", std::string("cannot be simulated: ") + e.what());
  }
}

}  // namespace ego4o::drivers::sim
