// The replay driver: exact re-emission in order, pacing at any speed on a virtual clock, truncated files, loops.
#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <thread>

#include "drivers/replay/recording.h"
#include "drivers/replay/replay_source.h"
#include "pipeline/core/clock.h"
#include "pipeline/core/config.h"
#include "tests/test_drv_support.h"
#include "tests/test_support.h"

using namespace ego4o;
using namespace ego4o::drivers;
using stream::ImuSample;
namespace fs = std::filesystem;

namespace {

constexpr int64_t kStart = 5'000'000'000LL;  // the recording's first host stamp
constexpr int64_t kPeriod = 2'000'000;       // 5 sensors interleaved, 100 Hz each

ImuSample sample(uint64_t i) {
  ImuSample s;
  s.location = static_cast<core::ImuLocation>(i % 5);
  s.sensor_id = 10 + static_cast<uint32_t>(i % 5);
  s.device_t_ns = static_cast<int64_t>(i) * kPeriod + 77;
  s.host_t_ns = kStart + static_cast<int64_t>(i) * kPeriod;
  s.seq = i / 5;
  s.acc_mps2 = stream::Vec3(0.01 * i, 9.81, -1.0 / (i + 1));
  s.acc_includes_gravity = true;
  s.q_world_sensor = core::Quat(Eigen::AngleAxisd(0.001 * i, core::Vec3::UnitY()));
  if (i % 2 == 0) s.gyro_radps = stream::Vec3(0.5, -0.25, 1e-3 * i);
  s.flags = 0;
  return s;
}

stream::CameraFrame frame(uint64_t k) {
  stream::CameraFrame f;
  f.camera_id = 3;
  f.host_t_ns = kStart + static_cast<int64_t>(k) * 10 * kPeriod + 1;
  f.device_t_ns = f.host_t_ns - 100;
  f.seq = k;
  f.width = 640;
  f.height = 480;
  f.stride_bytes = 640;
  f.format = stream::PixelFormat::kGray8;
  return f;
}

// n IMU samples (one chunk per `per_chunk` records), a config and a description at the start and a
// camera frame every 10th sample. Returns the file size after each chunk flush.
std::vector<uint64_t> write_recording(const fs::path& p, int n, size_t per_chunk, bool close = true,
                                      int64_t header_t_ns = kStart) {
  replay::WriterOptions opt;
  opt.flush_records = per_chunk;
  opt.flush_interval_s = 1e6;
  std::vector<uint64_t> ends;
  replay::RecordingWriter w(p.string(), opt, kStart);
  w.write_config(header_t_ns, "imu: []\n");
  w.write_description(header_t_ns, "a person walks");
  for (int i = 0; i < n; ++i) {
    w.write(sample(i));
    if (i % 10 == 0) w.write(frame(i / 10));
    if (ends.empty() || w.stats().bytes != ends.back()) ends.push_back(w.stats().bytes);
  }
  if (close) w.close();
  return ends;
}

// XORs the byte at `offset` of the file with `mask`, in place.
void flip_bits(const fs::path& p, uint64_t offset, uint8_t mask) {
  std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
  const auto at = static_cast<std::streamoff>(offset);
  f.seekg(at);
  char c = 0;
  f.read(&c, 1);
  c = static_cast<char>(c ^ static_cast<char>(mask));
  f.seekp(at);
  f.write(&c, 1);
  REQUIRE(f.good());
}

ReplayConfig config(const fs::path& p, double speed) {
  ReplayConfig c;
  c.path = p.string();
  c.speed = speed;
  c.mark_synthetic = false;
  return c;
}

}  // namespace

TEST_CASE("replay re-emits every sample and frame exactly, in file order") {
  const auto dir = test::temp_dir("drv_replay_exact");
  const auto p = dir / "a.e4rec";
  write_recording(p, 2000, 128);
  VirtualClock clock(0);
  ReplaySource src(config(p, 0), &clock);
  test::CollectSink sink;
  test::run_to_end(src, sink);
  const auto imu = sink.imu();
  REQUIRE(imu.size() == 2000);
  for (size_t i = 0; i < imu.size(); ++i) REQUIRE(test::same_sample(imu[i], sample(i)));
  const auto frames = sink.frames();
  REQUIRE(frames.size() == 200);
  for (size_t k = 0; k < frames.size(); ++k) {
    CHECK(frames[k].seq == k);
    CHECK(frames[k].host_t_ns == frame(k).host_t_ns);
    CHECK(frames[k].width == 640);
    CHECK(!frames[k].pixels);
  }
  const auto ev = sink.events();
  REQUIRE(ev.size() == 3);
  CHECK(ev[0].type == DriverEventType::kRecordedText);
  CHECK(ev[0].record_type == static_cast<uint16_t>(replay::RecordType::kConfig));
  CHECK(ev[0].kind == "yaml");
  CHECK(ev[1].text == "a person walks");
  CHECK(ev[2].type == DriverEventType::kEndOfStream);
  CHECK(src.stats().samples == 2200);
  CHECK(src.stats().parse_errors == 0);
  CHECK(src.report().clean_end);
  CHECK(src.passes() == 1);
}

TEST_CASE("replay marks samples synthetic by default and filters locations") {
  const auto dir = test::temp_dir("drv_replay_filter");
  const auto p = dir / "a.e4rec";
  write_recording(p, 100, 1000);
  auto c = config(p, 0);
  c.mark_synthetic = true;
  c.locations = (1u << core::index_of(core::ImuLocation::H)) | (1u << core::index_of(core::ImuLocation::RP));
  c.camera = false;
  c.text = false;
  ReplaySource src(c);
  test::CollectSink sink;
  test::run_to_end(src, sink);
  const auto imu = sink.imu();
  REQUIRE(imu.size() == 40);
  for (const auto& s : imu) {
    CHECK((s.location == core::ImuLocation::H || s.location == core::ImuLocation::RP));
    CHECK(s.flags == stream::kImuSynthetic);
  }
  CHECK(sink.frames().empty());
  CHECK(sink.events().size() == 1);
}

TEST_CASE("replay paces on the recording's stamps: speed 1 and 4 on a virtual clock, speed 0 quickly") {
  const auto dir = test::temp_dir("drv_replay_speed");
  const auto p = dir / "a.e4rec";
  write_recording(p, 501, 1000);  // stamps span 500 x 2 ms = 1 s
  for (double speed : {1.0, 4.0}) {
    VirtualClock clock(1'000'000);
    ReplaySource src(config(p, speed), &clock);
    test::CollectSink sink;
    test::run_to_end(src, sink);
    CHECK(sink.imu().size() == 501);
    // The last record is the camera frame 1 ns after the last sample: 1 s + 1 ns of stamps.
    CHECK(clock.now_ns() == 1'000'000 + static_cast<int64_t>((1e9 + 1) / speed));
  }
  {
    const auto big = dir / "big.e4rec";
    write_recording(big, 100000, 1000);  // 200 s of 5 sensors at 100 Hz
    ReplaySource src(config(big, 0));
    test::CollectSink sink;
    const auto t0 = std::chrono::steady_clock::now();
    test::run_to_end(src, sink);
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    CHECK(sink.imu().size() == 100000);
    WARN("replay speed 0: 110000 records in " << wall_s << " s");
  }
  {
    // Real time on the steady clock: 0.2 s of stamps take at least 0.2 s.
    const auto small = dir / "small.e4rec";
    write_recording(small, 101, 1000);
    ReplaySource src(config(small, 1.0));
    test::CollectSink sink;
    const auto t0 = std::chrono::steady_clock::now();
    test::run_to_end(src, sink);
    CHECK(std::chrono::steady_clock::now() - t0 >= std::chrono::milliseconds(195));
  }
}

TEST_CASE("text stamped before the first sample (data clock not started) does not hold up the replay") {
  // A daemon that starts recording before its first sample stamps the config and description with its
  // data clock, 0 in older recordings; the samples carry steady-clock stamps (here 5 s). Speed 1 must
  // take the samples' 1 s, not 6 s.
  const auto dir = test::temp_dir("drv_replay_header");
  const auto p = dir / "a.e4rec";
  write_recording(p, 501, 1000, true, /*header_t_ns=*/0);
  VirtualClock clock(1'000'000);
  auto cfg = config(p, 1.0);
  cfg.text = true;
  ReplaySource src(cfg, &clock);
  test::CollectSink sink;
  test::run_to_end(src, sink);
  CHECK(sink.imu().size() == 501);
  CHECK(clock.now_ns() == 1'000'000 + static_cast<int64_t>(1e9 + 1));
  bool description = false;
  for (const auto& ev : sink.events()) description = description || ev.text == "a person walks";
  CHECK(description);
}

namespace {

// 300 samples of the usual time line with the stamps of some moved by `shift_ns` (a sample index -> shift),
// and a description after sample 10. Returns the recorded stamps of the samples, in file order.
std::vector<int64_t> write_shifted(const fs::path& p, const std::vector<std::pair<int, int64_t>>& shifts) {
  replay::WriterOptions opt;
  opt.flush_interval_s = 1e6;
  replay::RecordingWriter w(p.string(), opt, kStart);
  w.write_config(kStart, "imu: []\n");
  std::vector<int64_t> stamps;
  for (int i = 0; i < 300; ++i) {
    ImuSample s = sample(i);
    for (const auto& [at, by] : shifts) {
      if (at == i) s.host_t_ns += by;
    }
    w.write(s);
    stamps.push_back(s.host_t_ns);
    if (i == 10) w.write_description(s.host_t_ns, "a person walks");
  }
  w.close();
  return stamps;
}

}  // namespace

TEST_CASE("an isolated stamp far off the recording's time line is skipped and counted; a real gap is replayed") {
  const auto dir = test::temp_dir("drv_replay_outlier");
  constexpr int64_t kDay = 86'400LL * 1'000'000'000LL;
  constexpr int64_t kSpan = 299 * kPeriod;
  SECTION("a day ahead, a day behind, the first and the last sample: each left out, not slept on") {
    const auto p = dir / "spikes.e4rec";
    // Sample 11 follows the description, which waits with sample 10 and must still come out.
    write_shifted(p,
                  {{0, kDay}, {11, kDay}, {100, -kDay}, {200, std::numeric_limits<int64_t>::max() / 2}, {299, kDay}});
    VirtualClock clock(1'000'000);
    ReplaySource src(config(p, 1.0), &clock);
    test::CollectSink sink;
    test::run_to_end(src, sink);
    const auto imu = sink.imu();
    REQUIRE(imu.size() == 295);
    for (const auto& s : imu) {
      CHECK(s.seq * 5 + core::index_of(s.location) != 0);
      CHECK(std::abs(s.host_t_ns - kStart) <= kSpan);
    }
    for (size_t i = 1; i < imu.size(); ++i) CHECK(imu[i].host_t_ns > imu[i - 1].host_t_ns);
    // Paced from sample 1 to sample 298: 297 periods, not a day.
    CHECK(clock.now_ns() == 1'000'000 + 297 * kPeriod);
    CHECK(src.stats().parse_errors == 5);
    CHECK(src.stats().samples == 295);
    const auto ev = sink.events();
    int errors = 0, description_at = -1;
    for (size_t k = 0; k < ev.size(); ++k) {
      if (ev[k].type == DriverEventType::kError) {
        ++errors;
        CHECK(ev[k].kind == "stamp_outlier");
        CHECK_THAT(ev[k].text, Catch::Contains("spikes.e4rec") && Catch::Contains("+86399.998 s off"));
      }
      if (ev[k].text == "a person walks") description_at = static_cast<int>(k);
    }
    CHECK(errors == 1);  // the first is said, the rest counted
    CHECK(description_at >= 0);
    CHECK(src.report().clean_end);
  }
  SECTION("a gap of 10 s in every sensor is replayed as recorded, and so are two far stamps in a row") {
    const auto p = dir / "gap.e4rec";
    std::vector<std::pair<int, int64_t>> shifts;
    for (int i = 150; i < 300; ++i) shifts.emplace_back(i, 10 * core::kNsPerSecond);
    shifts.emplace_back(50, kDay);
    shifts.emplace_back(51, kDay);
    const auto stamps = write_shifted(p, shifts);
    VirtualClock clock(1'000'000);
    ReplaySource src(config(p, 1.0), &clock);
    test::CollectSink sink;
    test::run_to_end(src, sink);
    const auto imu = sink.imu();
    REQUIRE(imu.size() == 300);
    for (size_t i = 0; i < imu.size(); ++i) CHECK(imu[i].host_t_ns == stamps[i]);
    CHECK(src.stats().parse_errors == 0);
  }
  SECTION("a loop's time shift is the span without the outlier") {
    const auto p = dir / "loop.e4rec";
    write_shifted(p, {{120, kDay}});
    auto c = config(p, 0);
    c.loop = true;
    ReplaySource src(c);
    test::CollectSink sink;
    src.start(sink);
    while (sink.imu_count() < 500) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    src.stop();
    const auto imu = sink.imu();
    REQUIRE(imu.size() >= 500);
    // Pass 1 starts one mean interval after pass 0's last sample (299 samples over 299 x 2 ms).
    CHECK(imu[299].host_t_ns == imu[0].host_t_ns + kSpan + kSpan / 298);
    CHECK(src.stats().parse_errors >= 2);  // once in each pass that reached it
  }
}

TEST_CASE("a truncated recording replays its whole chunks and reports what was discarded") {
  const auto dir = test::temp_dir("drv_replay_trunc");
  const auto p = dir / "a.e4rec";
  const auto ends = write_recording(p, 1000, 100);
  REQUIRE(ends.size() > 5);
  // Cut in the middle of the fourth chunk: a crash while writing it.
  const uint64_t cut = (ends[3] + ends[4]) / 2;
  fs::resize_file(p, cut);
  replay::RecordingReader ref(p.string());
  const auto expected = ref.read_all();
  int expected_imu = 0;
  for (const auto& r : expected) expected_imu += std::holds_alternative<ImuSample>(r);
  REQUIRE(expected_imu > 0);
  REQUIRE(expected_imu < 1000);

  ReplaySource src(config(p, 0));
  test::CollectSink sink;
  test::run_to_end(src, sink);
  const auto imu = sink.imu();
  REQUIRE(static_cast<int>(imu.size()) == expected_imu);
  for (size_t i = 0; i < imu.size(); ++i) REQUIRE(test::same_sample(imu[i], sample(i)));
  const auto rep = src.report();
  CHECK(!rep.clean_end);
  CHECK(rep.bytes_discarded == cut - ends[3]);
  CHECK(rep.chunks_discarded >= 1);
  CHECK(src.stats().parse_errors >= 1);
  const auto ev = sink.events();
  REQUIRE(ev.size() >= 2);
  CHECK(ev[ev.size() - 2].type == DriverEventType::kError);
  CHECK(ev[ev.size() - 2].kind == "truncated");
  CHECK(ev[ev.size() - 2].text.find("discarded") != std::string::npos);
  CHECK(ev.back().type == DriverEventType::kEndOfStream);
}

TEST_CASE("bytes after the footer (two recordings concatenated) are reported and counted, not dropped silently") {
  const auto dir = test::temp_dir("drv_replay_after_footer");
  const auto p = dir / "a.e4rec";
  write_recording(p, 200, 50);
  const auto first_size = fs::file_size(p);
  const auto q = dir / "b.e4rec";
  write_recording(q, 100, 50);
  {
    std::ofstream out(p, std::ios::binary | std::ios::app);
    std::ifstream in(q, std::ios::binary);
    out << in.rdbuf();
  }
  ReplaySource src(config(p, 0));
  test::CollectSink sink;
  test::run_to_end(src, sink);
  CHECK(sink.imu().size() == 200);  // the first recording, whole
  const auto rep = src.report();
  CHECK(rep.clean_end);
  CHECK(rep.bytes_discarded == fs::file_size(q));
  CHECK(rep.chunks_discarded == 1);
  CHECK_THAT(rep.stop_reason, Catch::Contains("after the footer at byte " + std::to_string(first_size)));
  CHECK(src.stats().parse_errors == 1);
  const auto ev = sink.events();
  REQUIRE(ev.size() >= 2);
  CHECK(ev[ev.size() - 2].type == DriverEventType::kError);
  CHECK(ev[ev.size() - 2].kind == "after_footer");
  CHECK_THAT(ev[ev.size() - 2].text, Catch::Contains("discarded"));
}

namespace {

// Calls `on_imu` with every sample as it arrives (the driver thread's view of the moment).
class ProbeSink final : public SampleSink {
 public:
  explicit ProbeSink(std::function<void(const ImuSample&)> on_imu) : on_imu_(std::move(on_imu)) {}
  void push_imu(const ImuSample& s) override { on_imu_(s); }
  void push_frame(const stream::CameraFrame&) override {}
  void push_event(const DriverEvent& e) override {
    if (e.type == DriverEventType::kEndOfStream) ended_ = true;
  }
  bool ended() const { return ended_; }

 private:
  std::function<void(const ImuSample&)> on_imu_;
  std::atomic<bool> ended_{false};
};

}  // namespace

TEST_CASE("a corrupt chunk mid-file is counted when the replay reaches it, not at the end of the pass") {
  const auto dir = test::temp_dir("drv_replay_corrupt_mid");
  const auto p = dir / "a.e4rec";
  const auto ends = write_recording(p, 1000, 100);
  REQUIRE(ends.size() > 6);
  // One flipped byte inside the second chunk of records (ends[0] is the file header): its checksum fails.
  flip_bits(p, (ends[1] + ends[2]) / 2, 0x5a);
  auto cfg = config(p, 0);
  cfg.skip_corrupt_chunks = true;
  ReplaySource src(cfg);
  std::atomic<uint64_t> errors_at_last_sample{0}, errors_at_first_sample{0};
  std::atomic<int> samples{0};
  ProbeSink sink([&](const ImuSample&) {
    const uint64_t e = src.stats().parse_errors;
    if (samples++ == 0) errors_at_first_sample = e;
    errors_at_last_sample = e;
  });
  src.start(sink);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!sink.ended() && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  src.stop();
  REQUIRE(sink.ended());
  CHECK(samples.load() < 1000);  // the damaged chunk's samples are left out...
  CHECK(samples.load() > 800);   // ...and the chunks after it replayed
  CHECK(errors_at_first_sample.load() == 0);
  CHECK(errors_at_last_sample.load() == 1);  // seen while samples still flowed
  CHECK(src.stats().parse_errors == 1);      // and not counted twice at the end
}

TEST_CASE("salvage replays every sample behind a damaged file header and reports it; stop mode refuses the file") {
  const auto dir = test::temp_dir("drv_replay_bad_header");
  const auto p = dir / "a.e4rec";
  write_recording(p, 500, 100);
  flip_bits(p, 20, 0x04);  // one bit of the header's start time: its CRC fails
  CHECK_THROWS_WITH(ReplaySource(config(p, 0)), Catch::Contains("corrupt"));
  auto cfg = config(p, 0);
  cfg.skip_corrupt_chunks = true;
  ReplaySource src(cfg);
  test::CollectSink sink;
  test::run_to_end(src, sink);
  const auto imu = sink.imu();
  REQUIRE(imu.size() == 500);
  for (size_t i = 0; i < imu.size(); ++i) REQUIRE(test::same_sample(imu[i], sample(i)));
  const auto rep = src.report();
  CHECK(rep.header_damaged);
  CHECK(rep.clean_end);
  CHECK(src.stats().parse_errors == 1);
  const auto ev = sink.events();
  REQUIRE(ev.size() >= 2);
  CHECK(ev[ev.size() - 2].type == DriverEventType::kError);
  CHECK(ev[ev.size() - 2].kind == "damaged_header");
  CHECK_THAT(ev[ev.size() - 2].text, Catch::Contains("damaged file header"));
}

TEST_CASE("looping replays shift time and sequence so both keep increasing") {
  const auto dir = test::temp_dir("drv_replay_loop");
  const auto p = dir / "a.e4rec";
  write_recording(p, 50, 1000);
  auto c = config(p, 0);
  c.loop = true;
  c.camera = false;
  ReplaySource src(c);
  test::CollectSink sink;
  src.start(sink);
  while (sink.imu_count() < 150) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  src.stop();
  CHECK(!src.finished());
  const auto imu = sink.imu();
  REQUIRE(imu.size() >= 150);
  CHECK(src.passes() >= 2);
  for (size_t i = 1; i < imu.size(); ++i) CHECK(imu[i].host_t_ns > imu[i - 1].host_t_ns);
  // Pass 1 is pass 0 shifted by the span (49 x 2 ms) plus one mean interval (2 ms); seq by 10.
  CHECK(imu[50].host_t_ns == imu[0].host_t_ns + 50 * kPeriod);
  CHECK(imu[50].seq == imu[0].seq + 10);
  CHECK(imu[50].acc_mps2 == imu[0].acc_mps2);
}

TEST_CASE("a loop whose passes deliver no sample ends after one pass, saying why, instead of spinning") {
  const auto dir = test::temp_dir("drv_replay_loop_empty");
  // Only text: a config and a description, no sample to pace on.
  const auto text_only = dir / "text.e4rec";
  write_recording(text_only, 0, 1000);
  // Samples, but the options filter every one out.
  const auto filtered = dir / "filtered.e4rec";
  write_recording(filtered, 50, 1000);
  for (const bool only_text : {true, false}) {
    auto c = config(only_text ? text_only : filtered, 1);
    c.loop = true;
    if (!only_text) {
      c.camera = false;
      c.imu = false;
    }
    ReplaySource src(c);
    test::CollectSink sink;
    src.start(sink);
    for (int i = 0; i < 2000 && !src.finished(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    REQUIRE(src.finished());
    src.stop();
    CHECK(src.passes() == 1);
    CHECK(sink.imu_count() == 0);
    const auto events = sink.events();
    const auto texts = std::count_if(events.begin(), events.end(),
                                     [](const DriverEvent& e) { return e.type == DriverEventType::kRecordedText; });
    CHECK(texts == 2);  // the config and the description, once
    const auto err = std::find_if(events.begin(), events.end(),
                                  [](const DriverEvent& e) { return e.type == DriverEventType::kError; });
    REQUIRE(err != events.end());
    CHECK_THAT(err->text, Catch::Contains("not looped") &&
                              Catch::Contains(only_text ? "the recording holds none" : "options leave none"));
    CHECK(events.back().type == DriverEventType::kEndOfStream);
  }
}

TEST_CASE("replay config errors name file:line:key; a missing or foreign file names the path key") {
  DriverOptions opt;
  opt.source_file = "r.yaml";
  opt.options = YAML::Load("path: x.e4rec\nspeeed: 2\n");
  CHECK_THROWS_WITH(load_replay_config(opt), Catch::Contains("r.yaml:2: key 'options.speeed' is not a known setting"));
  opt.options = YAML::Load("path: x.e4rec\nspeed: -2\n");
  CHECK_THROWS_WITH(load_replay_config(opt), Catch::Contains("r.yaml:2: key 'options.speed' must be >= 0"));
  opt.options = YAML::Load("path: x.e4rec\nlocations: [H, Q]\n");
  CHECK_THROWS_WITH(load_replay_config(opt), Catch::Contains("key 'options.locations' has 'Q'"));
  const auto dir = test::temp_dir("drv_replay_cfg");
  { std::ofstream(dir / "junk.e4rec") << "this is not a recording at all, just text"; }
  opt.options = YAML::Load("speed: 0\npath: " + (dir / "junk.e4rec").string() + "\n");
  CHECK_THROWS_WITH(make_replay_source(opt), Catch::Contains("r.yaml:2: key 'options.path' cannot be replayed"));
  opt.options = YAML::Load("path: " + (dir / "none.e4rec").string() + "\n");
  CHECK_THROWS_AS(make_replay_source(opt), core::ConfigError);
  const auto ok = dir / "ok.e4rec";
  write_recording(ok, 10, 100);
  opt.options = YAML::Load("path: " + ok.string() +
                           "\nspeed: 4\nloop: true\nimu: true\ncamera: false\ntext: false\n"
                           "skip_corrupt_chunks: true\nmark_synthetic: false\nlocations: [LW]\n");
  const auto c = load_replay_config(opt);
  CHECK(c.speed == 4);
  CHECK(c.loop);
  CHECK(!c.camera);
  CHECK(c.skip_corrupt_chunks);
  CHECK(c.locations == (1u << core::index_of(core::ImuLocation::LW)));
  CHECK(make_replay_source(opt) != nullptr);
}
