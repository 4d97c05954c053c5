// The `sim-camera` CameraSource: frames at a fixed rate from a fixed BufferPool, blank or a test pattern.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "drivers/sim/sim.h"
#include "pipeline/core/clock.h"

namespace ego4o::drivers::sim {

namespace {

uint32_t bytes_per_pixel(stream::PixelFormat f) { return f == stream::PixelFormat::kRgb8 ? 3 : 1; }

// Vertical bars 16 px wide in 8 grey levels; `shift` px to the right for the moving pattern, so a
// frame's first row tells which frame it is (tests read it back).
void fill(std::span<uint8_t> px, const SimCameraConfig& c, uint64_t shift) {
  if (c.pattern == CameraPattern::kBlank) {
    std::fill(px.begin(), px.end(), uint8_t{0});
    return;
  }
  const uint32_t bpp = bytes_per_pixel(c.format);
  const uint32_t stride = c.width * bpp;
  for (uint32_t x = 0; x < c.width; ++x) {
    const uint64_t xs = x + shift;
    const auto v = static_cast<uint8_t>(((xs / 16) % 8) * 32 + 16);
    for (uint32_t b = 0; b < bpp; ++b) px[x * bpp + b] = v;
  }
  for (uint32_t y = 1; y < c.height; ++y) std::copy_n(px.begin(), stride, px.begin() + y * stride);
}

const SimCameraConfig& validated(const SimCameraConfig& c) {
  c.validate();  // before the pool is sized from it
  return c;
}

class SimCamera final : public CameraSource {
 public:
  SimCamera(const SimCameraConfig& cfg, Clock* clock)
      : cfg_(validated(cfg)), pool_(size_t{cfg.width} * cfg.height * bytes_per_pixel(cfg.format), cfg.pool_buffers) {
    if (clock) {
      clock_ = clock;
    } else {
      owned_clock_ = make_clock(cfg.speed);
      clock_ = owned_clock_.get();
    }
  }
  ~SimCamera() override { stop(); }

  std::string name() const override { return "sim-camera"; }
  std::vector<CameraInfo> cameras() const override {
    return {{cfg_.camera_id, cfg_.width, cfg_.height, cfg_.format, cfg_.rate_hz}};
  }

  void start(SampleSink& sink) override {
    if (thread_.joinable() || started_) throw std::logic_error("sim-camera: start() called twice");
    started_ = true;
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

 private:
  void run(std::stop_token stop, SampleSink& sink) {
    const int64_t t0_ns = clock_->now_ns();
    Pacer pacer(*clock_, cfg_.speed);
    const int64_t total =
        cfg_.duration_s > 0 ? static_cast<int64_t>(std::ceil(cfg_.duration_s * cfg_.rate_hz - 1e-9)) : -1;
    const uint32_t stride = cfg_.width * bytes_per_pixel(cfg_.format);
    for (int64_t k = 0; total < 0 || k < total; ++k) {
      const int64_t t_ns = core::s_to_ns(static_cast<double>(k) / cfg_.rate_hz);
      if (!pacer.wait(t_ns, stop)) return;
      if (k == 0) {
        DriverEvent e;
        e.type = DriverEventType::kConnected;
        e.source = name();
        e.camera_id = cfg_.camera_id;
        e.host_t_ns = t0_ns;
        e.text = "simulated camera";
        sink.push_event(e);
      }
      stream::CameraFrame f;
      f.pixels = pool_.acquire();
      if (!f.pixels) {  // every buffer still held downstream: drop this frame, counted
        stats_.drops.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      fill(f.pixels.bytes(), cfg_, cfg_.pattern == CameraPattern::kMoving ? static_cast<uint64_t>(k) : 0);
      f.camera_id = cfg_.camera_id;
      f.device_t_ns = t_ns;
      f.host_t_ns = t0_ns + t_ns;
      f.seq = static_cast<uint64_t>(k);
      f.width = cfg_.width;
      f.height = cfg_.height;
      f.stride_bytes = stride;
      f.format = cfg_.format;
      sink.push_frame(f);
      stats_.samples.fetch_add(1, std::memory_order_relaxed);
    }
    DriverEvent e;
    e.type = DriverEventType::kEndOfStream;
    e.source = name();
    e.camera_id = cfg_.camera_id;
    e.host_t_ns = t0_ns + core::s_to_ns(cfg_.duration_s);
    sink.push_event(e);
    finished_.store(true, std::memory_order_release);
  }

  SimCameraConfig cfg_;
  stream::BufferPool pool_;
  std::unique_ptr<Clock> owned_clock_;
  Clock* clock_ = nullptr;
  AtomicDriverStats stats_;
  std::atomic<bool> finished_{false};
  bool started_ = false;
  std::jthread thread_;
};

}  // namespace

std::unique_ptr<CameraSource> make_sim_camera(const SimCameraConfig& cfg, Clock* clock) {
  return std::make_unique<SimCamera>(cfg, clock);
}

std::unique_ptr<CameraSource> make_sim_camera(const DriverOptions& opt) {
  return make_sim_camera(load_sim_camera_config(opt), opt.clock);
}

}  // namespace ego4o::drivers::sim
