// End to end through the driver interfaces: sim -> recording -> replay gives back the same samples.
#include <catch2/catch.hpp>

#include <filesystem>

#include "drivers/registry.h"
#include "drivers/replay/recording.h"
#include "drivers/replay/replay_source.h"
#include "drivers/sim/sim.h"
#include "tests/test_drv_support.h"
#include "tests/test_support.h"

using namespace ego4o;
using namespace ego4o::drivers;

namespace {

// A sink that writes what it gets into a recording, as `serve --record` does (behind a queue there).
class RecordingSink final : public SampleSink {
 public:
  explicit RecordingSink(const std::string& path) : w_(path) {}
  void push_imu(const stream::ImuSample& s) override {
    std::lock_guard lock(m_);
    w_.write(s);
  }
  void push_frame(const stream::CameraFrame& f) override {
    std::lock_guard lock(m_);
    w_.write(f);
  }
  void push_event(const DriverEvent& e) override {
    std::lock_guard lock(m_);
    if (e.type != DriverEventType::kEndOfStream) w_.write_event(e.host_t_ns, "driver", e.text);
  }
  void close() { w_.close(); }

 private:
  std::mutex m_;
  replay::RecordingWriter w_;
};

}  // namespace

TEST_CASE("sim through the registry, recorded, then replayed, gives back every sample") {
  const auto dir = test::temp_dir("drv_sim_replay");
  const auto path = (dir / "sim.e4rec").string();

  DriverOptions sim_opt;
  sim_opt.source_file = "test.yaml";
  sim_opt.options = YAML::Load(
      "rate_hz: 100\nspeed: 0\nduration_s: 8\ntimestamp_jitter_ms: 1\n"
      "disconnect: [{location: RW, at_s: 4, for_s: 1}]\n");
  test::CollectSink live;
  {
    auto sim = make_imu_source("sim", sim_opt);
    RecordingSink rec(path);
    struct Tee final : SampleSink {
      SampleSink& a;
      SampleSink& b;
      Tee(SampleSink& x, SampleSink& y) : a(x), b(y) {}
      void push_imu(const stream::ImuSample& s) override { a.push_imu(s), b.push_imu(s); }
      void push_frame(const stream::CameraFrame& f) override { a.push_frame(f), b.push_frame(f); }
      void push_event(const DriverEvent& e) override { a.push_event(e), b.push_event(e); }
    } tee(live, rec);
    test::run_to_end(*sim, tee);
    rec.close();
  }
  const auto want = live.imu();
  REQUIRE(want.size() > 3500);

  DriverOptions rep_opt;
  rep_opt.options = YAML::Load("speed: 0\nmark_synthetic: false\npath: " + path + "\n");
  auto rep = make_imu_source("replay", rep_opt);
  test::CollectSink back;
  test::run_to_end(*rep, back);
  const auto got = back.imu();
  REQUIRE(got.size() == want.size());
  for (size_t i = 0; i < got.size(); ++i) REQUIRE(test::same_sample(got[i], want[i]));
  // The sim's driver events came back as recorded text (connects, the disconnect, the reconnect).
  int texts = 0;
  for (const auto& e : back.events()) texts += e.type == DriverEventType::kRecordedText;
  CHECK(texts == 5 + 2);
}
