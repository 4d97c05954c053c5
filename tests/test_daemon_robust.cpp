// Hostile peers: malformed control requests, raw garbage on both TCP ports, a flooding DEALER and a stuck subscriber;
// the daemon answers, counts and goes on.
#include <catch2/catch.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>

#include <csignal>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <iostream>
#include <random>

#include "daemon/runtime/recorder.h"
#include "drivers/replay/recording.h"
#include "pipeline/core/clock.h"
#include "pipeline/stream/estimator.h"
#include "tests/test_daemon_support.h"

using namespace ego4o;
using test::DaemonThread;
using test::Subscriber;

namespace {

// Connects a plain TCP socket to 127.0.0.1:port, writes `payload` and closes.
void tcp_send(int port, const std::string& payload) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  REQUIRE(fd >= 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  REQUIRE(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
  (void)::send(fd, payload.data(), payload.size(), MSG_NOSIGNAL);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ::close(fd);
}

std::string noise(size_t bytes, uint32_t seed) {
  std::mt19937 rng(seed);
  std::string n(bytes, '\0');
  for (auto& c : n) c = static_cast<char>(rng());
  return n;
}

// A valid ZMTP 3.0 greeting announcing a security mechanism nobody speaks: ZeroMQ must fail the
// handshake (ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL, mechanism mismatch) and drop the peer.
std::string bad_greeting() {
  std::string g("\xff\0\0\0\0\0\0\0\x01\x7f\x03\x00", 12);
  std::string mech = "GARBAGE";
  mech.resize(20, '\0');
  g += mech;
  g += std::string(1, '\0');   // as-server
  g += std::string(31, '\0');  // filler
  return g + noise(256, 7);
}

// The kinematic estimator, failing at its fifth token step: the inference thread's exception path.
class FailingEstimator final : public stream::PoseEstimator {
 public:
  std::string name() const override { return "failing"; }
  std::vector<stream::PoseFrame> push_step(const stream::TokenStep& step) override {
    if (++steps_ == 5) throw std::runtime_error("injected estimator failure");
    return inner_.push_step(step);
  }
  void reset() override { inner_.reset(); }

 private:
  stream::KinematicEstimator inner_;
  int steps_ = 0;
};

std::unique_ptr<stream::PoseEstimator> make_failing(const stream::EstimatorSpec&) {
  return std::make_unique<FailingEstimator>();
}

// The head sensor at 60 Hz on this machine's clock for 2.5 s, as a device would stamp it, each sample passed
// through `edit` first: a driver bug or a corrupt device clock or counter.
class ScriptedSource final : public drivers::ImuSource {
 public:
  static constexpr int kSamples = 150;
  using Edit = std::function<void(int k, stream::ImuSample& s)>;

  ScriptedSource(std::string name, Edit edit) : name_(std::move(name)), edit_(std::move(edit)) {}
  ~ScriptedSource() override { stop(); }
  std::string name() const override { return name_; }
  std::vector<drivers::ImuSensorInfo> sensors() const override { return {{core::ImuLocation::H, 7, 60.0}}; }
  void start(drivers::SampleSink& sink) override {
    thread_ = std::jthread([this, &sink](std::stop_token stop) {
      for (int k = 0; k < kSamples && !stop.stop_requested(); ++k) {
        stream::ImuSample s;
        s.location = core::ImuLocation::H;
        s.sensor_id = 7;
        s.seq = static_cast<uint64_t>(k);
        s.host_t_ns = core::now_ns();
        s.device_t_ns = s.host_t_ns;
        s.acc_mps2 = stream::Vec3(0, 0, 9.81);
        s.q_world_sensor = core::Quat::Identity();
        edit_(k, s);
        sink.push_imu(s);
        pushed_.fetch_add(1);
        std::this_thread::sleep_for(std::chrono::microseconds(16'667));
      }
      drivers::DriverEvent e;
      e.type = drivers::DriverEventType::kEndOfStream;
      e.source = name();
      e.host_t_ns = core::now_ns();
      sink.push_event(e);
      finished_ = true;
    });
  }
  void stop() override {
    if (thread_.joinable()) {
      thread_.request_stop();
      thread_.join();
    }
  }
  bool finished() const override { return finished_; }
  drivers::DriverStats stats() const override { return {pushed_.load(), 0, 0, 0, 0}; }

 private:
  std::string name_;
  Edit edit_;
  std::atomic<uint64_t> pushed_{0};
  std::atomic<bool> finished_{false};
  std::jthread thread_;  // last: joined before the members it uses go
};

v1::Reply parse_reply(const zmq::message_t& m) {
  v1::Reply r;
  REQUIRE(r.ParseFromArray(m.data(), static_cast<int>(m.size())));
  return r;
}

}  // namespace

TEST_CASE("malformed requests and socket garbage are answered or dropped, counted, and never stop the daemon",
          "[daemon][integration]") {
  zmq::context_t ctx(1);
  DaemonThread d(DaemonThread::options(test::daemon_yaml("  max_request_bytes: 1024\n  status_period_s: 0.5\n",
                                                         "stream:\n  calibration:\n    window_s: 1.0\n"
                                                         "imu:\n  - driver: sim\n    options:\n      speed: 1\n")));
  Subscriber sub(ctx, d.pub(), {"pose"});
  const std::string ctl_ep = d.ctl();
  const int pub_port = test::port_of(d.pub()), ctl_port = test::port_of(ctl_ep);
  test::ControlClient ctl(ctx, ctl_ep);
  REQUIRE(sub.wait_for([](const auto& m) { return m.size() >= 8; }, 5.0));

  // REQ peers: every malformed request gets an error reply, and the socket keeps working.
  auto rep = ctl.send_frames({std::string("\xff\xfe\xfd\xfc garbage", 12)});
  REQUIRE(rep);
  CHECK_FALSE(rep->ok());
  CHECK_THAT(rep->error(), Catch::Contains("not an ego4o.v1.Request"));
  rep = ctl.send_frames({test::status_request().SerializeAsString(), "second frame"});
  REQUIRE(rep);
  CHECK_FALSE(rep->ok());
  CHECK_THAT(rep->error(), Catch::Contains("one frame"));
  // Past the 16 frames the server keeps (the rest freed as they arrive): still one reply, and the envelope
  // (kept first) still routes it back.
  rep = ctl.send_frames(std::vector<std::string>(40, test::status_request().SerializeAsString()));
  REQUIRE(rep);
  CHECK_FALSE(rep->ok());
  CHECK_THAT(rep->error(), Catch::Contains("one frame"));
  v1::Request big;
  big.set_id(77);
  big.mutable_set_description()->set_text(std::string(3000, 'z'));
  rep = ctl.request(big);
  REQUIRE(rep);
  CHECK_FALSE(rep->ok());
  CHECK_THAT(rep->error(), Catch::Contains("max_request_bytes"));
  rep = ctl.request(v1::Request{});
  REQUIRE(rep);
  CHECK_FALSE(rep->ok());
  v1::Request mask;
  mask.set_id(78);
  mask.mutable_set_active_sensors()->set_mask(0xff);
  rep = ctl.request(mask);
  REQUIRE(rep);
  CHECK_FALSE(rep->ok());
  CHECK(rep->id() == 78);
  rep = ctl.send_frames({std::string()});  // an empty frame parses as an empty Request
  REQUIRE(rep);
  CHECK_FALSE(rep->ok());

  {  // A DEALER without the REQ envelope, then one that floods and never reads.
    zmq::socket_t dealer(ctx, zmq::socket_type::dealer);
    dealer.set(zmq::sockopt::linger, 0);
    dealer.connect(ctl_ep);
    dealer.send(zmq::str_buffer("\x08\x01\x52"), zmq::send_flags::none);  // id 1, then a truncated field
    zmq::pollitem_t it[] = {{dealer.handle(), 0, ZMQ_POLLIN, 0}};
    zmq::poll(it, 1, std::chrono::milliseconds(3000));
    REQUIRE((it[0].revents & ZMQ_POLLIN));
    zmq::message_t m;
    REQUIRE(dealer.recv(m));
    CHECK_FALSE(parse_reply(m).ok());
    zmq::socket_t flood(ctx, zmq::socket_type::dealer);
    flood.set(zmq::sockopt::linger, 0);
    flood.set(zmq::sockopt::rcvhwm, 1);
    flood.connect(ctl_ep);
    const std::string st = test::status_request().SerializeAsString();
    for (int i = 0; i < 3000; ++i) {
      flood.send(zmq::str_buffer(""), zmq::send_flags::sndmore);
      flood.send(zmq::buffer(st), zmq::send_flags::none);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }

  // Raw TCP on both ports: noise, and a greeting with an unknown mechanism. ZeroMQ drops those
  // peers (noise may also pass as a ZMTP 1.0 peer and be dropped on its first bad frame).
  for (int i = 0; i < 3; ++i) {
    tcp_send(pub_port, noise(4096, 10 + i));
    tcp_send(ctl_port, noise(4096, 20 + i));
  }
  tcp_send(pub_port, bad_greeting());
  tcp_send(ctl_port, bad_greeting());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  // Still answering (not wedged) and still publishing.
  test::ControlClient fresh(ctx, ctl_ep);
  rep = fresh.request(test::status_request(99));
  REQUIRE(rep);
  CHECK(rep->ok());
  CHECK(rep->id() == 99);
  const auto& st = rep->status();
  CHECK(test::error_count(st, "control_parse_error") >= 2);
  // >=: noise taken for a ZMTP 1.0 peer may add a few messages of its own.
  CHECK(test::error_count(st, "control_wrong_parts") >= 2);
  CHECK(test::error_count(st, "control_oversized") >= 1);
  CHECK(test::error_count(st, "control_empty_command") >= 2);
  CHECK(test::error_count(st, "control_bad_argument") >= 1);
  const uint64_t hs_ctl = test::error_count(st, "control_handshake_failed");
  const uint64_t hs_pub = test::error_count(st, "publish_handshake_failed");
  std::cout << "robust: handshake failures counted: control " << hs_ctl << ", publish " << hs_pub << "\n";
  CHECK(hs_ctl >= 1);
  CHECK(hs_pub >= 1);
  CHECK(d.rt().control_counters().requests >= 1000);  // the flood was read, not left to wedge the socket
  const size_t before = sub.count("pose");
  REQUIRE(sub.wait_for([&](const auto& m) { return m.size() >= before + 20; }, 3.0));

  // `shutdown` replies first, then the daemon stops in order with exit code 0.
  v1::Request down;
  down.set_id(100);
  down.mutable_shutdown();
  rep = fresh.request(down);
  REQUIRE(rep);
  CHECK(rep->ok());
  REQUIRE(d.wait_done(5.0));
  CHECK(d.result().exit_code == 0);
  CHECK(d.result().reason == "control shutdown");
  const auto poses = sub.decoded<v1::Pose>("pose");
  for (size_t i = 1; i < poses.size(); ++i) CHECK(poses[i].seq() == poses[i - 1].seq() + 1);
}

TEST_CASE("a stuck subscriber never blocks the daemon; nodrop makes its drops counted", "[daemon][integration]") {
  for (const bool nodrop : {false, true}) {
    INFO("nodrop " << nodrop);
    // ipc (unix sockets): small kernel buffers, so the stuck subscriber's queue fills quickly.
    const std::string ep =
        fmt::format("ipc:///tmp/ego4o-test-robust-{}-{}.ipc", nodrop ? "nodrop" : "drop", ::getpid());
    zmq::context_t ctx(1);
    // 120 s of stream at 40x real time (3 s), poses and IMU frames: ~7200 messages at 2400/s, far
    // more than the stuck subscriber's HWM and buffers hold, at a rate a reading subscriber keeps up with.
    const std::string yaml = fmt::format(
        "log_level: warn\n"
        "model:\n  kind: kinematic\n"
        "publish:\n"
        "  pub_endpoint: {}\n"
        "  control_endpoint: {}-ctl\n"
        "  send_hwm: 1000\n"
        "  publish_imu: true\n"
        "  nodrop: {}\n"
        "  wait_for_subscribers: 2\n"
        "imu:\n  - driver: sim\n    options:\n      speed: 40\n      duration_s: 120\n",
        ep, ep, nodrop ? "true" : "false");
    DaemonThread d(DaemonThread::options(yaml, false));
    zmq::socket_t stuck(ctx, zmq::socket_type::sub);  // reads nothing until the end
    stuck.set(zmq::sockopt::rcvhwm, 1);
    stuck.set(zmq::sockopt::rcvbuf, 4096);
    stuck.set(zmq::sockopt::linger, 0);
    stuck.set(zmq::sockopt::subscribe, "");
    stuck.connect(ep);
    Subscriber fast(ctx, ep, {"pose"});
    const auto t0 = std::chrono::steady_clock::now();
    REQUIRE(d.wait_done(60.0));  // would hang if a send blocked
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    fast.stop();
    uint64_t stuck_got = 0;
    for (zmq::message_t m; stuck.recv(m, zmq::recv_flags::dontwait);) stuck_got += !m.more();
    const auto c = d.rt().publisher_counters();
    const auto poses = fast.decoded<v1::Pose>("pose");
    uint64_t gaps = 0;
    for (size_t i = 1; i < poses.size(); ++i) gaps += poses[i].seq() - poses[i - 1].seq() - 1;
    const uint64_t all = c.sent[0] + c.sent[1] + c.sent[2] + c.sent[3];
    std::cout << "robust: nodrop=" << nodrop << ": " << all << " messages numbered (" << c.sent[0] << " poses), "
              << c.refused << " sends refused; stuck subscriber got " << stuck_got << ", fast subscriber "
              << poses.size() << " poses with " << gaps << " missing; run " << took << " s\n";
    CHECK(d.result().exit_code == 0);
    REQUIRE(c.sent[0] > 1000);
    CHECK(stuck_got < all / 2);  // the stuck one lost most of it
    if (nodrop) {
      CHECK(c.refused > 0);  // counted: the stuck subscriber's HWM refused sends for everyone
      CHECK(poses.size() < c.sent[0]);
      CHECK(poses.size() + c.refused + c.queue_drops >= c.sent[0]);  // every pose not received is counted
    } else {
      CHECK(c.refused == 0);  // ZeroMQ dropped for the stuck one only, invisibly to the daemon
      CHECK(gaps == 0);
      CHECK(poses.size() == c.sent[0]);
    }
  }
}

TEST_CASE("messages the publisher queue drops leave seq gaps, and events are never among them",
          "[daemon][integration]") {
  zmq::context_t ctx(1);
  // The simulated wearer as fast as the pipeline runs (speed 0) into a 16-message publisher queue: poses and
  // IMU frames come faster than the publisher thread sends them, so the queue drops the oldest.
  DaemonThread d(DaemonThread::options(
      test::daemon_yaml("  send_hwm: 1000000\n  queue_capacity: 16\n  publish_imu: true\n"
                        "  wait_for_subscribers: 2\n",  // pose and event, one client
                        "stream:\n  calibration:\n    window_s: 1.0\n"
                        "imu:\n  - driver: sim\n    options:\n      speed: 0\n      duration_s: 120\n"),
      false));
  Subscriber sub(ctx, d.pub(), {"pose", "event"}, 1000000);
  REQUIRE(d.wait_done(120.0));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  sub.stop();
  const auto c = d.rt().publisher_counters();
  CHECK(d.result().exit_code == 0);
  REQUIRE(c.queue_drops > 0);  // the case under test happened
  CHECK(c.event_queue_drops == 0);
  // Poses: the numbers missing are the queue's drops (ZeroMQ's HWM is far away), and show as gaps; the queue
  // drops the oldest, so the last pose numbered arrives.
  const auto poses = sub.decoded<v1::Pose>("pose");
  REQUIRE(poses.size() > 10);
  for (size_t i = 1; i < poses.size(); ++i) REQUIRE(poses[i].seq() > poses[i - 1].seq());
  const uint64_t missing = c.sent[0] - poses.size();
  CHECK(missing > 0);
  CHECK(missing <= c.queue_drops);
  CHECK(poses.back().seq() == c.sent[0] - 1);
  // Events (calibration, sensors connected, shutdown): all of them, contiguous from 0.
  const auto events = sub.decoded<v1::Event>("event");
  REQUIRE(events.size() == c.sent[3]);
  for (size_t i = 0; i < events.size(); ++i) CHECK(events[i].seq() == i);
  CHECK(events.back().kind() == v1::EVENT_KIND_SHUTDOWN);
}

TEST_CASE("two drivers claiming one location are refused at startup, naming both", "[daemon][integration]") {
  const std::string yaml = test::daemon_yaml("",
                                             "imu:\n"
                                             "  - driver: sim\n"
                                             "    options: {locations: [H, LW], rate_hz: 60}\n"
                                             "  - driver: sim\n"
                                             "    options: {locations: [RW, H], rate_hz: 60}\n");
  auto opt = DaemonThread::options(yaml);
  CHECK_THROWS_WITH(runtime::Runtime(std::move(opt)),
                    Catch::Contains("imu[1]") && Catch::Contains("location H is already read by imu[0] (sim)"));
}

TEST_CASE("a model directory without model.json is refused at startup, naming model.dir and its line",
          "[daemon][integration]") {
  const std::string yaml =
      "log_level: warn\n"
      "model:\n  kind: capture\n  dir: no/such/model\n"
      "publish:\n  pub_endpoint: tcp://127.0.0.1:0\n  control_endpoint: tcp://127.0.0.1:0\n";
  auto opt = DaemonThread::options(yaml);
  CHECK_THROWS_WITH(runtime::Runtime(std::move(opt)),
                    Catch::Contains("<test>:4: key 'model.dir' names 'no/such/model', which holds no model.json") &&
                        Catch::Contains("working directory"));
}

TEST_CASE("a bad driver option is refused at startup, naming the entry's key in the daemon config",
          "[daemon][integration]") {
  const std::string yaml = test::daemon_yaml("",
                                             "imu:\n"
                                             "  - driver: sim\n"
                                             "    options: {locations: [H], rate_hz: 60}\n"
                                             "  - driver: sim\n"
                                             "    options: {locations: [LW], rate_hz: 0}\n");
  auto opt = DaemonThread::options(yaml);
  CHECK_THROWS_WITH(runtime::Runtime(std::move(opt)),
                    Catch::Contains("key 'imu[1].options.rate_hz' must be in [1, 2000]"));
}

TEST_CASE("a failing runtime thread stops the daemon in order: exit code 1, the recording closed with its footer",
          "[daemon][integration]") {
  const auto dir = test::daemon_temp_dir("daemon_thread_failure");
  const std::string rec = (dir / "failing.e4rec").string();
  const std::string sim = "\nimu:\n  - driver: sim\n    options:\n      speed: 1\n";
  auto opt = DaemonThread::options(test::daemon_yaml("", "record:\n  path: " + rec + sim));
  opt.estimators.add("kinematic", make_failing, "the kinematic estimator, failing at its fifth step");
  DaemonThread d(std::move(opt), 60.0);
  REQUIRE(d.wait_done(30.0));  // long before the 60 s: the failure stops it
  CHECK(d.result().exit_code == 1);
  CHECK_THAT(d.result().reason, Catch::Contains("inference failure"));

  replay::RecordingReader r(rec);
  size_t samples = 0;
  while (auto x = r.next()) samples += std::holds_alternative<stream::ImuSample>(*x);
  CHECK(r.report().clean_end);
  CHECK(samples >= 5 * 4 * 5);  // at least the five steps' samples of five sensors were kept
}

namespace {

// A process-wide cap on file sizes (RLIMIT_FSIZE) for one scope: a write past it fails with EFBIG, which
// stands in for a full disk. SIGXFSZ is ignored meanwhile, so the write fails instead of killing the test.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    previous_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    REQUIRE(::getrlimit(RLIMIT_FSIZE, &previous_) == 0);
    rlimit l = previous_;
    l.rlim_cur = bytes;
    REQUIRE(::setrlimit(RLIMIT_FSIZE, &l) == 0);
  }
  ~FileSizeLimit() {
    ::setrlimit(RLIMIT_FSIZE, &previous_);
    std::signal(SIGXFSZ, previous_handler_);
  }
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;

 private:
  rlimit previous_{};
  void (*previous_handler_)(int) = SIG_DFL;
};

}  // namespace

TEST_CASE("a recording write error: every record after it is counted lost, and the file keeps what came before",
          "[daemon][recording]") {
  const auto dir = test::daemon_temp_dir("recorder_write_error");
  const std::string path = (dir / "full.e4rec").string();
  daemon::RecordSection opt;
  opt.flush_records = 50;  // small chunks: several are written before the cap
  constexpr int kPushed = 3000;
  runtime::RecorderStats st;
  {
    FileSizeLimit cap(16 * 1024);
    runtime::Recorder rec(path, opt, /*lossless=*/true, 0);
    for (int k = 0; k < kPushed; ++k) {
      stream::ImuSample s;
      s.location = core::ImuLocation::LW;
      s.seq = static_cast<uint64_t>(k);
      s.host_t_ns = k * 10'000'000LL;
      s.acc_mps2 = stream::Vec3(0, 9.81, 0);
      s.q_world_sensor = core::Quat::Identity();
      rec.push(s);
    }
    rec.stop();
    st = rec.stats();
  }
  CHECK_THAT(st.error, Catch::Contains(path) && Catch::Contains("write failed"));
  CHECK(st.dropped == 0);  // lossless: nothing refused by the queue
  CHECK(st.records > 0);
  CHECK(st.records + st.lost == kPushed);  // every record is either in the file or counted lost
  CHECK(st.bytes <= 16 * 1024);
  // The file holds exactly the chunks written before the error, read back like a crash-truncated file: no
  // retry from the destructor appended anything after the torn chunk.
  replay::RecordingReader r(path);
  uint64_t samples = 0;
  int64_t last_seq = -1;
  while (auto x = r.next()) {
    const auto* s = std::get_if<stream::ImuSample>(&*x);
    REQUIRE(s);
    CHECK(static_cast<int64_t>(s->seq) == last_seq + 1);
    last_seq = static_cast<int64_t>(s->seq);
    ++samples;
  }
  CHECK(samples == st.records);
  CHECK_FALSE(r.report().clean_end);
}

TEST_CASE("a daemon whose recording failed goes on capturing and exits with status 1, naming the recording",
          "[daemon][integration][recording]") {
  const auto dir = test::daemon_temp_dir("daemon_recording_error");
  const std::string rec = (dir / "full.e4rec").string();
  auto opt = DaemonThread::options(test::daemon_yaml(
      "", "record:\n  path: " + rec + "\n  flush_records: 20\nimu:\n  - driver: sim\n    options:\n      speed: 1\n"));
  FileSizeLimit cap(8 * 1024);
  DaemonThread d(std::move(opt), 1.5);
  REQUIRE(d.wait_done(30.0));
  CHECK(d.result().exit_code == 1);
  CHECK_THAT(d.result().reason, Catch::Contains("--for-s") && Catch::Contains("the recording " + rec + " failed") &&
                                    Catch::Contains("records lost"));
}

TEST_CASE("a sample stamped far in the future is refused and counted, and the poses go on", "[daemon][integration]") {
  zmq::context_t ctx(1);
  auto opt = DaemonThread::options(
      test::daemon_yaml("  status_period_s: 0.5\n  wait_for_subscribers: 1\n  wait_timeout_s: 5\n", ""));
  // Sample 30 (0.5 s in) is stamped an hour ahead.
  opt.extra_sources.push_back(std::make_unique<ScriptedSource>("future-stamp", [](int k, stream::ImuSample& s) {
    if (k == 30) s.host_t_ns += 3600 * core::kNsPerSecond;
  }));
  DaemonThread d(std::move(opt));
  Subscriber sub(ctx, d.pub());
  REQUIRE(d.wait_done(15.0));
  const int64_t done_ns = core::now_ns();
  CHECK(d.result().exit_code == 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  sub.stop();
  const auto statuses = sub.decoded<v1::Status>("status");
  REQUIRE_FALSE(statuses.empty());
  CHECK(test::error_count(statuses.back(), "future_sample") == 1);
  // Accepted, the sample would move the frame clock an hour ahead: a burst of held frames stamped then, and
  // every later sample late. Refused, the 2.5 s give about 75 frames, none of them ahead of the wall clock.
  const auto poses = sub.decoded<v1::Pose>("pose");
  CHECK(poses.size() >= 50);
  const auto ahead =
      std::count_if(poses.begin(), poses.end(), [&](const v1::Pose& p) { return p.frame_t_ns() > done_ns; });
  CHECK(ahead == 0);
  CHECK(test::error_count(statuses.back(), "late_samples") == 0);
}

namespace {

// Runs a daemon on one ScriptedSource to its end; the status messages a subscriber got (at least one).
std::vector<v1::Status> scripted_statuses(const std::string& name, ScriptedSource::Edit edit) {
  zmq::context_t ctx(1);
  auto opt = DaemonThread::options(
      test::daemon_yaml("  status_period_s: 0.5\n  wait_for_subscribers: 1\n  wait_timeout_s: 5\n", ""));
  opt.extra_sources.push_back(std::make_unique<ScriptedSource>(name, std::move(edit)));
  DaemonThread d(std::move(opt));
  Subscriber sub(ctx, d.pub());
  REQUIRE(d.wait_done(15.0));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  sub.stop();
  auto statuses = sub.decoded<v1::Status>("status");
  REQUIRE_FALSE(statuses.empty());
  return statuses;
}

}  // namespace

TEST_CASE("a sequence number that jumps by billions is counted as one counter reset, not as lost samples",
          "[daemon][integration]") {
  // From sample 50 on the counter restarts near 2^62 (a device reset, or a damaged field); sample 100 is lost.
  const auto statuses = scripted_statuses("seq-reset", [](int k, stream::ImuSample& s) {
    if (k >= 50) s.seq = (uint64_t{1} << 62) + static_cast<uint64_t>(k) + (k > 100 ? 1 : 0);
  });
  CHECK(test::error_count(statuses.back(), "seq_reset") == 1);
  REQUIRE(statuses.back().sensors_size() > 0);
  uint64_t gaps = 0;
  for (const auto& x : statuses.back().sensors()) gaps += x.seq_gaps();
  CHECK(gaps == 1);  // the one lost sample, counted from the new numbering
}

TEST_CASE("a swapped pair is reordering, not loss, and a repeated sequence number is refused, all counted",
          "[daemon][integration]") {
  // Samples 20 and 21 come swapped (21, 20); sample 60 repeats 59's number (a retransmission), so 60 is lost.
  const auto statuses = scripted_statuses("seq-order", [](int k, stream::ImuSample& s) {
    if (k == 20) s.seq = 21;
    if (k == 21) s.seq = 20;
    if (k == 60) s.seq = 59;
  });
  const auto& last = statuses.back();
  CHECK(test::error_count(last, "seq_duplicate") == 1);
  CHECK(test::error_count(last, "seq_reset") == 0);
  CHECK(test::error_count(last, "resampler_duplicate") == 0);
  CHECK(test::error_count(last, "resampler_overflow") == 0);
  REQUIRE(last.sensors_size() == 1);
  const auto& h = last.sensors(0);
  CHECK(h.seq_gaps() == 1);  // number 60 only: the swap took its gap back
  CHECK(h.seq_reordered() == 1);
  CHECK(h.seq_duplicates() == 1);
  CHECK(h.samples() == ScriptedSource::kSamples - 1);
}

namespace {

// The kinematic estimator held at its first step until the test opens the gate: with stream.deterministic
// the full inference queue then blocks the pipeline thread, which stops taking commands.
std::atomic<bool> g_gate_open{true};
std::atomic<int> g_steps_entered{0};  // push_step calls so far

class GatedEstimator final : public stream::PoseEstimator {
 public:
  std::string name() const override { return "gated"; }
  std::vector<stream::PoseFrame> push_step(const stream::TokenStep& step) override {
    g_steps_entered.fetch_add(1);
    while (!g_gate_open.load()) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    return inner_.push_step(step);
  }
  void reset() override { inner_.reset(); }

 private:
  stream::KinematicEstimator inner_;
};

std::unique_ptr<stream::PoseEstimator> make_gated(const stream::EstimatorSpec&) {
  return std::make_unique<GatedEstimator>();
}

}  // namespace

TEST_CASE("a command answered busy was withdrawn: it does not run once the pipeline moves again",
          "[daemon][integration]") {
  zmq::context_t ctx(1);
  const auto dir = test::daemon_temp_dir("daemon_busy_withdrawn");
  const std::string rec = (dir / "late.e4rec").string();
  g_gate_open = false;
  g_steps_entered = 0;
  auto opt = DaemonThread::options(test::daemon_yaml("  control_timeout_s: 0.3\n",
                                                     "stream:\n  deterministic: true\n  inference_queue: 1\n"
                                                     "imu:\n  - driver: sim\n    options:\n      speed: 1\n"));
  opt.estimators.add("kinematic", make_gated, "the kinematic estimator, held until the test says go");
  DaemonThread d(std::move(opt), 60.0);
  test::ControlClient ctl(ctx, d.ctl());
  // Stuck for sure: the estimator holds step 0, the one-step queue fills with step 1, and the pipeline waits to
  // push step 2, 8 frames (267 ms of the real-time sim) later. Anchored on the first step, not on the start
  // time, which a loaded machine stretches (a fixed 500 ms from the start was sometimes too early).
  for (int i = 0; i < 1000 && g_steps_entered.load() == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  REQUIRE(g_steps_entered.load() > 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  v1::Request r;
  r.set_id(1);
  r.mutable_start_recording()->set_path(rec);
  const auto busy = ctl.request(r);
  REQUIRE(busy);
  CHECK_FALSE(busy->ok());
  CHECK_THAT(busy->error(), Catch::Contains("busy") && Catch::Contains("will not run"));
  g_gate_open = true;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the pipeline runs its queued commands now
  v1::Request st;
  st.set_id(2);
  st.mutable_status();
  const auto after = ctl.request(st);
  REQUIRE(after);
  CHECK(after->ok());
  CHECK_FALSE(after->status().recording().active());
  CHECK_FALSE(std::filesystem::exists(rec));
  CHECK(d.stop("test end").exit_code == 0);
}
