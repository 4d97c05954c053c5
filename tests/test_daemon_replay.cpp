// Recording and replay: a live run's recording replayed through the same pipeline reproduces its poses bit for bit; a
// truncated one replays up to its last chunk.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <iostream>

#include "drivers/replay/recording.h"
#include "tests/test_daemon_support.h"

using namespace ego4o;
using test::DaemonThread;
using test::Subscriber;

namespace {

// Both runs share the stream section: frames depend on it.
const std::string kStream =
    "stream:\n"
    "  stale_after_s: 0.3\n"
    "  calibration:\n"
    "    window_s: 1.0\n";

std::string live_yaml(const std::string& rec, const std::string& sim_extra, bool deterministic) {
  return test::daemon_yaml("  send_hwm: 100000\n  wait_for_subscribers: 1\n  wait_timeout_s: 5\n",
                           kStream + (deterministic ? "  deterministic: true\n" : "") +
                               "record:\n"
                               "  path: " +
                               rec +
                               "\n"
                               "imu:\n"
                               "  - driver: sim\n"
                               "    options:\n"
                               "      rate_hz: 60\n" +
                               sim_extra);
}

std::string replay_yaml(const std::string& rec, const std::string& speed = "0", const std::string& publish_extra = "",
                        bool deterministic = true) {
  return test::daemon_yaml("  send_hwm: 100000\n  wait_for_subscribers: 1\n  wait_timeout_s: 5\n" + publish_extra,
                           kStream + (deterministic ? "  deterministic: true\n" : "") +
                               "imu:\n"
                               "  - driver: replay\n"
                               "    options:\n"
                               "      path: " +
                               rec +
                               "\n"
                               "      speed: " +
                               speed + "\n");
}

// Runs a daemon to its end with one subscriber attached; returns its poses, events and status messages.
struct Run {
  std::vector<v1::Pose> poses;
  std::vector<v1::Event> events;
  std::vector<v1::Status> statuses;
  runtime::RunResult result;
};

Run run_daemon(zmq::context_t& ctx, const std::string& yaml, bool live_clock, std::optional<double> for_s,
               const std::function<void(test::ControlClient&)>& during = {}) {
  DaemonThread d(DaemonThread::options(yaml, live_clock), for_s);
  Subscriber sub(ctx, d.pub());
  test::ControlClient ctl(ctx, d.ctl());
  if (during) during(ctl);
  REQUIRE(d.wait_done(30.0));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  sub.stop();
  return {sub.decoded<v1::Pose>("pose"), sub.decoded<v1::Event>("event"), sub.decoded<v1::Status>("status"),
          d.result()};
}

// Bitwise equality of everything but seq and publish time (replays publish on their own schedule).
bool same_pose(const v1::Pose& a, const v1::Pose& b) {
  auto bits = [](const auto& rf) {
    std::string s(rf.size() * sizeof(float), '\0');
    if (rf.size()) std::memcpy(s.data(), rf.data(), s.size());
    return s;
  };
  return a.frame_index() == b.frame_index() && a.t_ns() == b.t_ns() && a.frame_t_ns() == b.frame_t_ns() &&
         a.active_sensors() == b.active_sensors() && a.num_joints() == b.num_joints() &&
         bits(a.local_quat_wxyz()) == bits(b.local_quat_wxyz()) &&
         bits(a.joint_positions_m()) == bits(b.joint_positions_m()) &&
         a.root_translation_m().SerializeAsString() == b.root_translation_m().SerializeAsString() &&
         a.confidence() == b.confidence();
}

void check_same(const std::vector<v1::Pose>& a, const std::vector<v1::Pose>& b, size_t n) {
  REQUIRE(a.size() >= n);
  REQUIRE(b.size() >= n);
  size_t diff = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!same_pose(a[i], b[i])) {
      if (diff == 0)
        UNSCOPED_INFO("first difference at pose " << i << " (frame " << a[i].frame_index() << " vs "
                                                  << b[i].frame_index() << ")");
      ++diff;
    }
  }
  CHECK(diff == 0);
}

bool has_event(const std::vector<v1::Event>& ev, v1::EventKind k) {
  for (const auto& e : ev) {
    if (e.kind() == k) return true;
  }
  return false;
}

}  // namespace

TEST_CASE("replaying a live run's recording reproduces its poses bit for bit", "[daemon][integration][replay]") {
  zmq::context_t ctx(1);
  const auto dir = test::daemon_temp_dir("daemon_replay");
  const std::string rec = (dir / "live.e4rec").string();

  // Live: real time (drop-oldest rings, wall-clock silence fallback), a sensor lost and back, and
  // two control commands whose effect (the active mask) must reappear at the same frames.
  const Run live = run_daemon(
      ctx,
      live_yaml(rec, "      speed: 1\n      disconnect:\n        - {location: LW, at_s: 2.0, for_s: 0.6}\n", false),
      true, 4.5, [](test::ControlClient& ctl) {
        std::this_thread::sleep_for(std::chrono::milliseconds(3000));
        v1::Request m;
        m.mutable_set_active_sensors()->set_mask(0b01110);  // without H and RP
        REQUIRE(ctl.request(m));
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
        m.mutable_set_active_sensors()->set_mask(0b11111);
        REQUIRE(ctl.request(m));
      });
  CHECK(live.result.exit_code == 0);
  REQUIRE(live.poses.size() > 100);
  CHECK(has_event(live.events, v1::EVENT_KIND_RECORDING_STARTED));
  CHECK(has_event(live.events, v1::EVENT_KIND_RECORDING_STOPPED));
  bool saw_command_mask = false;
  for (const auto& p : live.poses) saw_command_mask = saw_command_mask || p.active_sensors() == 0b01110;
  CHECK(saw_command_mask);

  {  // The file closed cleanly (footer) and holds the config, the samples and the commands.
    replay::RecordingReader r(rec);
    size_t imu = 0, events = 0, configs = 0;
    while (auto x = r.next()) {
      if (std::holds_alternative<stream::ImuSample>(*x)) ++imu;
      if (auto* t = std::get_if<replay::TextRecord>(&*x)) {
        configs += t->type == replay::RecordType::kConfig;
        events += t->type == replay::RecordType::kEvent && t->kind == "set_active_sensors";
      }
    }
    CHECK(r.report().clean_end);
    CHECK(configs == 1);
    CHECK(events == 2);
    CHECK(imu > 4 * 60 * 4);
  }

  // Replay as fast as possible through the same pipeline. live_clock stays on, as `ego4o replay` leaves it: the
  // replay source's recorded stamps turn the latency off by themselves (ImuSource::live_stamps).
  const Run replay = run_daemon(ctx, replay_yaml(rec), true, std::nullopt);
  CHECK(replay.result.exit_code == 0);
  REQUIRE_FALSE(replay.statuses.empty());
  for (const auto& st : replay.statuses) CHECK(st.latency().count() == 0);
  CHECK_THAT(replay.result.reason, Catch::Contains("finished"));
  std::cout << "replay: live " << live.poses.size() << " poses, replay " << replay.poses.size() << " poses\n";
  CHECK(replay.poses.size() == live.poses.size());
  check_same(live.poses, replay.poses, std::min(live.poses.size(), replay.poses.size()));
  for (size_t i = 0; i < replay.poses.size(); ++i) CHECK(replay.poses[i].seq() == i);

  // A recording cut mid-chunk (a crash) replays up to its last whole chunk: a prefix of the same
  // poses, except the last token steps, which the cut's flush decides without the later samples.
  const std::string cut = (dir / "cut.e4rec").string();
  std::filesystem::copy_file(rec, cut);
  const auto size = std::filesystem::file_size(cut);
  std::filesystem::resize_file(cut, size * 6 / 10 + 7);
  const Run trunc = run_daemon(ctx, replay_yaml(cut), false, std::nullopt);
  CHECK(trunc.result.exit_code == 0);
  std::cout << "replay: truncated to 60 % -> " << trunc.poses.size() << " poses\n";
  REQUIRE(trunc.poses.size() > 40);
  CHECK(trunc.poses.size() < replay.poses.size());
  check_same(replay.poses, trunc.poses, trunc.poses.size() - 8);
  CHECK(has_event(trunc.events, v1::EVENT_KIND_ERROR));  // the replay driver reports the torn tail
}

TEST_CASE("the replay driver in a live (not deterministic) serve: its old stamps are not compared with the wall clock",
          "[daemon][integration][replay]") {
  zmq::context_t ctx(1);
  const auto dir = test::daemon_temp_dir("daemon_replay_live");
  const std::string rec = (dir / "two_s.e4rec").string();
  const Run recorded =
      run_daemon(ctx, live_yaml(rec, "      speed: 0\n      duration_s: 2\n", true), false, std::nullopt);
  REQUIRE(recorded.result.exit_code == 0);
  REQUIRE(recorded.poses.size() > 40);
  // Served at speed 1 with drop-oldest rings and the silence fallback on: the fallback measures silence from
  // the newest sample, so the frames follow the samples instead of jumping to today (all late, all absent).
  const Run served = run_daemon(ctx, replay_yaml(rec, "1", "  status_period_s: 0.25\n", false), true, std::nullopt);
  CHECK(served.result.exit_code == 0);
  REQUIRE_FALSE(served.statuses.empty());
  const auto& last = served.statuses.back();
  CHECK(test::error_count(last, "late_samples") == 0);
  CHECK(test::error_count(last, "resampler_skipped_frames") == 0);
  bool all_present = false;
  for (const auto& st : served.statuses) {
    int present = 0;
    for (const auto& x : st.sensors()) present += x.present();
    all_present = all_present || present == 5;
  }
  CHECK(all_present);
  // Before the fix every pose was published without sensors. Now they carry the sensors the recorded run's
  // did (none only while the calibration window runs, as there).
  auto with_all = [](const std::vector<v1::Pose>& v) {
    return std::count_if(v.begin(), v.end(), [](const v1::Pose& p) { return p.active_sensors() == 0b11111; });
  };
  std::cout << "replay in serve: recorded " << recorded.poses.size() << " poses (" << with_all(recorded.poses)
            << " with every sensor), served " << served.poses.size() << " (" << with_all(served.poses) << ")\n";
  CHECK(served.poses.size() + 4 >= recorded.poses.size());
  CHECK(with_all(served.poses) + 4 >= with_all(recorded.poses));
  CHECK(with_all(recorded.poses) > 20);
}

TEST_CASE("deterministic runs and their replays agree, and start_recording mid-run writes a replayable file",
          "[daemon][integration][replay]") {
  zmq::context_t ctx(1);
  const auto dir = test::daemon_temp_dir("daemon_replay_det");
  const std::string rec = (dir / "fast.e4rec").string();
  const Run a = run_daemon(
      ctx,
      live_yaml(
          rec,
          "      speed: 0\n      duration_s: 8\n      disconnect:\n        - {location: RW, at_s: 5.0, for_s: 1.0}\n",
          true),
      false, std::nullopt);
  CHECK(a.result.exit_code == 0);
  CHECK(a.poses.size() >= 8 * 30 - 8);
  CHECK(a.poses.size() <= 8 * 30);
  const Run b = run_daemon(ctx, replay_yaml(rec), false, std::nullopt);
  REQUIRE(b.poses.size() == a.poses.size());
  check_same(a.poses, b.poses, a.poses.size());
  bool rw_lost = false;
  for (const auto& p : a.poses) rw_lost = rw_lost || (p.active_sensors() == 0b11011);
  CHECK(rw_lost);

  // start_recording / stop_recording over the control socket; the file reads cleanly.
  const std::string mid = (dir / "mid.e4rec").string();
  const Run c = run_daemon(ctx,
                           test::daemon_yaml("  wait_for_subscribers: 1\n",
                                             kStream + "imu:\n  - driver: sim\n    options:\n      speed: 1\n"),
                           true, 2.0, [&](test::ControlClient& ctl) {
                             v1::Request r;
                             r.mutable_stop_recording();
                             auto rep = ctl.request(r);
                             REQUIRE(rep);
                             CHECK_FALSE(rep->ok());  // nothing to stop yet
                             CHECK_THAT(rep->error(), Catch::Contains("no recording"));
                             r.mutable_start_recording()->set_path(mid);
                             rep = ctl.request(r);
                             REQUIRE(rep);
                             CHECK(rep->ok());
                             CHECK(rep->status().recording().active());
                             CHECK(rep->status().recording().path() == mid);
                             rep = ctl.request(r);  // twice
                             REQUIRE(rep);
                             CHECK_FALSE(rep->ok());
                             std::this_thread::sleep_for(std::chrono::milliseconds(800));
                             r.mutable_stop_recording();
                             rep = ctl.request(r);
                             REQUIRE(rep);
                             CHECK(rep->ok());
                             CHECK_FALSE(rep->status().recording().active());
                             r.mutable_start_recording()->set_path(mid);  // never overwritten
                             rep = ctl.request(r);
                             REQUIRE(rep);
                             CHECK_FALSE(rep->ok());
                             CHECK_THAT(rep->error(), Catch::Contains("already exists"));
                             r.mutable_start_recording()->set_path("/proc/ego4o-cannot-write-here.e4rec");
                             rep = ctl.request(r);
                             REQUIRE(rep);
                             CHECK_FALSE(rep->ok());
                             CHECK_THAT(rep->error(), Catch::Contains("cannot record"));
                           });
  CHECK(c.result.exit_code == 0);
  replay::RecordingReader r(mid);
  size_t imu = 0;
  while (auto x = r.next()) imu += std::holds_alternative<stream::ImuSample>(*x);
  CHECK(r.report().clean_end);
  CHECK(imu > 5 * 60 / 2);  // ~0.8 s of 5 sensors at 60 Hz
}

TEST_CASE(
    "damaged set_active_sensors and description records in a recording are skipped and counted, the valid "
    "ones applied",
    "[daemon][integration][replay]") {
  zmq::context_t ctx(1);
  const auto dir = test::daemon_temp_dir("daemon_replay_bad_mask");
  const std::string rec = (dir / "clean.e4rec").string();
  const Run a = run_daemon(ctx, live_yaml(rec, "      speed: 0\n      duration_s: 3\n", true), false, std::nullopt);
  REQUIRE(a.result.exit_code == 0);

  // The same recording with four mask records after its 200th sample: three damaged, one valid (LW + RW + LP);
  // then three descriptions: over 4096 bytes, Latin-1 (not UTF-8, which would make every Status unparseable), valid.
  const std::string bad = (dir / "bad-mask.e4rec").string();
  {
    replay::RecordingReader r(rec);
    replay::RecordingWriter w(bad, {}, r.start_host_t_ns());
    size_t samples = 0;
    while (auto x = r.next()) {
      if (auto* s = std::get_if<stream::ImuSample>(&*x)) {
        w.write(*s);
        if (++samples == 200) {
          for (const char* text : {"99", "12abc", "", "14"}) w.write_event(s->host_t_ns, "set_active_sensors", text);
          for (const std::string text : {std::string(5000, 'a'), std::string("caf\xe9"), std::string("a person waves")})
            w.write_description(s->host_t_ns, text);
        }
      } else if (auto* t = std::get_if<replay::TextRecord>(&*x)) {
        w.write_text(t->type, t->host_t_ns, t->kind, t->text);
      }
    }
    REQUIRE(samples > 200);
  }

  // At speed 1 the run lasts the recording's 3 s, long enough for status messages after the records.
  const Run b = run_daemon(ctx, replay_yaml(bad, "1", "  status_period_s: 0.2\n"), false, std::nullopt);
  CHECK(b.result.exit_code == 0);
  CHECK_THAT(b.result.reason, Catch::Contains("finished"));
  REQUIRE_FALSE(b.statuses.empty());
  CHECK(test::error_count(b.statuses.back(), "driver_parse_error") == 5);
  CHECK(b.statuses.back().description() == "a person waves");
  const auto& poses = b.poses;
  REQUIRE_FALSE(poses.empty());
  bool applied = false;
  for (const auto& p : poses) applied = applied || p.active_sensors() == 0b01110;
  CHECK(applied);
  CHECK(poses.back().active_sensors() == 0b01110);  // nothing else changed the mask afterwards
}
