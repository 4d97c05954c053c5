// The simulated camera: rate, timestamps, test pattern, bounded buffer pool with counted drops, config errors.
#include <catch2/catch.hpp>

#include "drivers/sim/sim.h"
#include "pipeline/core/clock.h"
#include "tests/test_drv_support.h"

using namespace ego4o;
using namespace ego4o::drivers;

namespace {

// Looks at each frame and lets it go at once, as a consumer that keeps up would.
class PeekSink final : public SampleSink {
 public:
  void push_imu(const stream::ImuSample&) override {}
  void push_frame(const stream::CameraFrame& f) override {
    seqs.push_back(f.seq);
    first_px.push_back(f.pixels.bytes().empty() ? -1 : f.pixels.bytes()[0]);
    px_at_row5_col20.push_back(
        f.pixels.bytes()[5 * f.stride_bytes + 20 * (f.format == stream::PixelFormat::kRgb8 ? 3 : 1)]);
    stamps.push_back(f.host_t_ns);
  }
  void push_event(const DriverEvent& e) override { events.push_back(e); }
  std::vector<uint64_t> seqs;
  std::vector<int> first_px, px_at_row5_col20;
  std::vector<int64_t> stamps;
  std::vector<DriverEvent> events;
};

}  // namespace

TEST_CASE("sim-camera delivers frames at its rate with a moving pattern") {
  sim::SimCameraConfig c;
  c.rate_hz = 30;
  c.width = 64;
  c.height = 8;
  c.duration_s = 1.0;
  c.speed = 0;
  VirtualClock clock(0);
  PeekSink sink;
  auto cam = sim::make_sim_camera(c, &clock);
  test::run_to_end(*cam, sink);
  REQUIRE(sink.seqs.size() == 30);
  for (size_t k = 0; k < 30; ++k) {
    CHECK(sink.seqs[k] == k);
    CHECK(sink.stamps[k] == core::s_to_ns(k / 30.0));
    CHECK(sink.first_px[k] == static_cast<int>(((k / 16) % 8) * 32 + 16));
    CHECK(sink.px_at_row5_col20[k] == static_cast<int>((((20 + k) / 16) % 8) * 32 + 16));
  }
  CHECK(cam->stats().samples == 30);
  CHECK(cam->stats().drops == 0);
  REQUIRE(sink.events.size() == 2);
  CHECK(sink.events.front().type == DriverEventType::kConnected);
  CHECK(sink.events.back().type == DriverEventType::kEndOfStream);
}

TEST_CASE("sim-camera drops (and counts) frames when every pooled buffer is held downstream") {
  sim::SimCameraConfig c;
  c.width = 16;
  c.height = 16;
  c.format = stream::PixelFormat::kRgb8;
  c.pool_buffers = 4;
  c.duration_s = 1.0;
  c.speed = 0;
  c.pattern = sim::CameraPattern::kBlank;
  test::CollectSink sink;  // keeps every frame, hence every buffer
  auto cam = sim::make_sim_camera(c);
  test::run_to_end(*cam, sink);
  const auto frames = sink.frames();
  REQUIRE(frames.size() == 4);
  CHECK(frames[0].pixels.size() == 16u * 16u * 3u);
  CHECK(frames[0].stride_bytes == 48);
  CHECK(frames[0].pixels.bytes()[100] == 0);
  CHECK(cam->stats().drops == 26);
}

TEST_CASE("sim-camera config errors name file:line:key") {
  DriverOptions opt;
  opt.source_file = "cam.yaml";
  opt.options = YAML::Load("width: 64\nformat: yuv\n");
  CHECK_THROWS_WITH(sim::load_sim_camera_config(opt),
                    Catch::Contains("cam.yaml:2: key 'options.format' must be gray8 or rgb8"));
  opt.options = YAML::Load("width: 0\n");
  CHECK_THROWS_WITH(sim::load_sim_camera_config(opt),
                    Catch::Contains("cam.yaml:1: key 'options.width' must be in [1, 8192]"));
  opt.options = YAML::Load("fps: 30\n");
  CHECK_THROWS_WITH(sim::load_sim_camera_config(opt), Catch::Contains("key 'options.fps' is not a known setting"));
  opt.options = YAML::Load("pattern: bars\nrate_hz: 15\npool_buffers: 2\n");
  const auto c = sim::load_sim_camera_config(opt);
  CHECK(c.pattern == sim::CameraPattern::kBars);
  CHECK(c.rate_hz == 15);
  CHECK(c.pool_buffers == 2);
}
