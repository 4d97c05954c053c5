// The ego4o executable end to end: serve + tap + the Python example, SIGTERM/SIGINT/control shutdown, record + replay,
// startup errors.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <fstream>
#include <iostream>
#include <sstream>
#include <tuple>

#include "drivers/replay/recording.h"
#include "tests/test_daemon_support.h"

using namespace ego4o;
using test::Child;

namespace {

const std::string kExe = EGO4O_EXE;

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) {
    if (!l.empty()) out.push_back(l);
  }
  return out;
}

std::vector<nlohmann::json> json_lines(const std::filesystem::path& p) {
  std::vector<nlohmann::json> out;
  for (const auto& l : lines_of(test::read_text(p))) out.push_back(nlohmann::json::parse(l));
  return out;
}

size_t count_prefix(const std::string& text, const std::string& prefix) {
  size_t n = 0;
  for (const auto& l : lines_of(text)) n += l.rfind(prefix, 0) == 0;
  return n;
}

}  // namespace

TEST_CASE("serve publishes to tap and to the Python example, and stops cleanly on SIGTERM",
          "[daemon][integration][cli]") {
  const auto dir = test::daemon_temp_dir("daemon_cli_serve");
  const auto ep = test::free_endpoints();
  Child serve({kExe, "serve", "--config", "configs/test-serve.yaml", "--pub", ep.pub, "--control", ep.ctl},
              (dir / "serve.out").string(), (dir / "serve.err").string());

  Child tap({kExe, "tap", "--endpoint", ep.pub, "--count", "45", "--json", "--timeout-s", "10"},
            (dir / "tap.jsonl").string(), (dir / "tap.err").string());
  const auto tap_rc = tap.wait(20.0);
  REQUIRE(tap_rc);
  CHECK(*tap_rc == 0);
  const auto poses = json_lines(dir / "tap.jsonl");
  REQUIRE(poses.size() == 45);
  for (size_t i = 0; i < poses.size(); ++i) {
    CHECK(poses[i]["topic"] == "pose");
    CHECK(poses[i]["joint_positions_m"].size() == 66);
    if (i > 0) CHECK(poses[i]["seq"].get<uint64_t>() == poses[i - 1]["seq"].get<uint64_t>() + 1);
  }

  Child status({kExe, "tap", "--endpoint", ep.pub, "--topic", "status", "--count", "2", "--timeout-s", "10"},
               (dir / "status.out").string(), (dir / "status.err").string());
  REQUIRE(status.wait(15.0) == std::optional<int>(0));
  const std::string st = test::read_text(dir / "status.out");
  CHECK(count_prefix(st, "status seq=") == 2);
  CHECK_THAT(st, Catch::Contains("rate=") && Catch::Contains("latency p50="));

  // The Python example (pyzmq + protobuf from Debian, ego4o_pb2 generated at build time).
  Child py({"/usr/bin/python3", "examples/python/subscribe.py", "--endpoint", ep.pub, "--count", "60", "--proto-dir",
            EGO4O_PY_PROTO_DIR, "--timeout-s", "10"},
           (dir / "py.out").string(), (dir / "py.err").string());
  const auto py_rc = py.wait(30.0);
  REQUIRE(py_rc);
  INFO("python stderr: " << test::read_text(dir / "py.err"));
  CHECK(*py_rc == 0);
  const std::string py_out = test::read_text(dir / "py.out");
  CHECK(count_prefix(py_out, "pose seq=") == 60);
  CHECK_THAT(py_out, Catch::Contains("received 60 poses, 0 lost"));

  serve.signal(SIGTERM);
  const auto rc = serve.wait(10.0);
  REQUIRE(rc);
  INFO("serve stderr: " << test::read_text(dir / "serve.err"));
  CHECK(*rc == 0);
}

TEST_CASE("serve stops with exit code 0 on SIGINT and on the control shutdown", "[daemon][integration][cli]") {
  const auto dir = test::daemon_temp_dir("daemon_cli_stop");
  {
    const auto ep = test::free_endpoints();
    Child serve({kExe, "serve", "--config", "configs/test-serve.yaml", "--pub", ep.pub, "--control", ep.ctl},
                (dir / "a.out").string(), (dir / "a.err").string());
    zmq::context_t ctx(1);
    test::ControlClient ctl(ctx, ep.ctl);
    std::optional<v1::Reply> rep;
    for (int i = 0; i < 20 && !rep; ++i) rep = ctl.request(test::status_request(), 500);  // until it is up
    REQUIRE(rep);
    v1::Request down;
    down.set_id(5);
    down.mutable_shutdown();
    rep = ctl.request(down);
    REQUIRE(rep);
    CHECK(rep->ok());
    CHECK(rep->id() == 5);
    const auto rc = serve.wait(10.0);
    REQUIRE(rc);
    CHECK(*rc == 0);
  }
  {
    const auto ep = test::free_endpoints();
    Child serve({kExe, "serve", "--config", "configs/test-serve.yaml", "--pub", ep.pub, "--control", ep.ctl},
                (dir / "b.out").string(), (dir / "b.err").string());
    Child tap({kExe, "tap", "--endpoint", ep.pub, "--count", "5", "--timeout-s", "10"}, (dir / "tap.out").string(),
              (dir / "tap.err").string());
    REQUIRE(tap.wait(15.0) == std::optional<int>(0));  // it is publishing
    serve.signal(SIGINT);
    const auto rc = serve.wait(10.0);
    REQUIRE(rc);
    CHECK(*rc == 0);
  }
}

TEST_CASE("ego4o control sends one command and prints the reply; usage errors exit 2", "[daemon][integration][cli]") {
  const auto dir = test::daemon_temp_dir("daemon_cli_control");
  const auto ep = test::free_endpoints();
  Child serve({kExe, "serve", "--config", "configs/test-serve.yaml", "--pub", ep.pub, "--control", ep.ctl},
              (dir / "serve.out").string(), (dir / "serve.err").string());
  int n = 0;
  const auto control = [&](std::vector<std::string> args, double timeout_s = 20.0) {
    args.insert(args.begin(), {kExe, "control", "--endpoint", ep.ctl});
    const std::string base = (dir / ("c" + std::to_string(n++))).string();
    Child c(args, base + ".out", base + ".err");
    const auto rc = c.wait(timeout_s);
    REQUIRE(rc);
    return std::tuple<int, std::string, std::string>(*rc, test::read_text(base + ".out"),
                                                     test::read_text(base + ".err"));
  };
  auto [rc, out, err] = control({"status"});
  for (int i = 0; i < 20 && rc == 3; ++i) std::tie(rc, out, err) = control({"--timeout-s", "0.5", "status"});
  REQUIRE(rc == 0);  // up
  CHECK_THAT(out, Catch::StartsWith("ok\n") && Catch::Contains("status seq="));
  std::tie(rc, out, err) = control({"describe", "a person walks in a circle"});
  CHECK(rc == 0);
  std::tie(rc, out, err) = control({"--json", "status"});
  CHECK(rc == 0);
  CHECK(nlohmann::json::parse(out)["status"]["description"] == "a person walks in a circle");
  std::tie(rc, out, err) = control({"sensors", "LW+RW"});
  CHECK(rc == 0);
  CHECK_THAT(out, Catch::Contains("enabled=LW,RW"));
  std::tie(rc, out, err) = control({"stop-recording"});  // none is running: the daemon refuses, exit 1
  CHECK(rc == 1);
  CHECK_THAT(out, Catch::StartsWith("refused: "));
  std::tie(rc, out, err) = control({"sensors", "LW,XX"});  // usage error: not sent
  CHECK(rc == 2);
  CHECK_THAT(err + out, Catch::Contains("'XX' is not a location"));
  std::tie(rc, out, err) = control({"shutdown"});
  CHECK(rc == 0);
  REQUIRE(serve.wait(10.0) == std::optional<int>(0));
  // Nobody there any more: no reply, exit 3.
  std::tie(rc, out, err) = control({"--timeout-s", "0.5", "status"});
  CHECK(rc == 3);
  CHECK_THAT(err, Catch::Contains("no reply from " + ep.ctl));

  // A mistyped command is named, not "A subcommand is required"; usage errors exit 2.
  Child typo({kExe, "sreve"}, (dir / "typo.out").string(), (dir / "typo.err").string());
  REQUIRE(typo.wait(10.0) == std::optional<int>(2));
  CHECK_THAT(test::read_text(dir / "typo.err"), Catch::Contains("unknown command 'sreve'"));
  Child typo2({kExe, "dataset", "biuld"}, (dir / "typo2.out").string(), (dir / "typo2.err").string());
  REQUIRE(typo2.wait(10.0) == std::optional<int>(2));
  CHECK_THAT(test::read_text(dir / "typo2.err"), Catch::Contains("unknown command 'biuld' (ego4o dataset --help"));
  // A misspelt required option is named, not reported as the missing one.
  Child typo3({kExe, "serve", "--confg", "configs/test-serve.yaml"}, (dir / "typo3.out").string(),
              (dir / "typo3.err").string());
  REQUIRE(typo3.wait(10.0) == std::optional<int>(2));
  CHECK_THAT(test::read_text(dir / "typo3.err"), Catch::Contains("unexpected arguments: --confg"));
  CHECK_THAT(test::read_text(dir / "typo3.err"), !Catch::Contains("is required"));
  // A refinement setting without --refine would silently do nothing: it is a usage error.
  Child refine({kExe, "eval", "capture", "--model", "models/default", "--data", dir.string(), "--refine-iters", "5"},
               (dir / "refine.out").string(), (dir / "refine.err").string());
  REQUIRE(refine.wait(10.0) == std::optional<int>(2));
  CHECK_THAT(test::read_text(dir / "refine.err"), Catch::Contains("--refine-iters requires --refine"));
  // So is a code temperature under argmax decoding (the default), which it cannot change.
  Child hot({kExe, "eval", "capture", "--model", "models/default", "--data", dir.string(), "--code-temperature", "1.5"},
            (dir / "hot.out").string(), (dir / "hot.err").string());
  REQUIRE(hot.wait(10.0) == std::optional<int>(2));
  CHECK_THAT(test::read_text(dir / "hot.err"), Catch::Contains("--code-temperature") && Catch::Contains("argmax"));
}

TEST_CASE("startup errors exit 1 and name the key or the endpoint", "[daemon][integration][cli]") {
  const auto dir = test::daemon_temp_dir("daemon_cli_errors");
  {
    // spdlog reads an unknown level name as "off": refused on the command line, as log_level is in the file.
    Child serve({kExe, "serve", "--config", "configs/test-serve.yaml", "--log-level", "INFO"},
                (dir / "level.out").string(), (dir / "level.err").string());
    const auto rc = serve.wait(20.0);
    REQUIRE(rc);
    CHECK(*rc != 0);
    CHECK_THAT(test::read_text(dir / "level.err") + test::read_text(dir / "level.out"),
               Catch::Contains("--log-level") && Catch::Contains("INFO"));
  }
  {
    std::ofstream(dir / "bad.yaml") << "model:\n  kind: kinematic\npublish:\n  num_joints: 23\n";
    Child serve({kExe, "serve", "--config", (dir / "bad.yaml").string()}, (dir / "bad.out").string(),
                (dir / "bad.err").string());
    REQUIRE(serve.wait(20.0) == std::optional<int>(1));
    const std::string err = test::read_text(dir / "bad.err") + test::read_text(dir / "bad.out");
    CHECK_THAT(err, Catch::Contains("bad.yaml:4") && Catch::Contains("publish.num_joints"));
  }
  {
    std::ofstream(dir / "nomodel.yaml") << "model:\n  kind: capture\n  dir: /nonexistent/model\n";
    const auto ep = test::free_endpoints();
    Child serve({kExe, "serve", "--config", (dir / "nomodel.yaml").string(), "--pub", ep.pub, "--control", ep.ctl},
                (dir / "m.out").string(), (dir / "m.err").string());
    REQUIRE(serve.wait(20.0) == std::optional<int>(1));
    const std::string err = test::read_text(dir / "m.err") + test::read_text(dir / "m.out");
    // Without the libtorch estimator plugged in: "model.kind 'capture' is not available"; with it: the missing dir.
    CHECK_THAT(err, Catch::Contains("capture") || Catch::Contains("/nonexistent/model"));
  }
  {  // The same endpoint twice: the second daemon names it and exits 1.
    const auto ep = test::free_endpoints();
    const std::string other_ctl = test::free_endpoints().ctl;
    Child first({kExe, "serve", "--config", "configs/test-serve.yaml", "--pub", ep.pub, "--control", ep.ctl},
                (dir / "f.out").string(), (dir / "f.err").string());
    Child tap({kExe, "tap", "--endpoint", ep.pub, "--count", "1", "--timeout-s", "10"}, (dir / "t.out").string(),
              (dir / "t.err").string());
    REQUIRE(tap.wait(15.0) == std::optional<int>(0));
    Child second({kExe, "serve", "--config", "configs/test-serve.yaml", "--pub", ep.pub, "--control", other_ctl},
                 (dir / "s.out").string(), (dir / "s.err").string());
    REQUIRE(second.wait(20.0) == std::optional<int>(1));
    CHECK_THAT(test::read_text(dir / "s.err") + test::read_text(dir / "s.out"), Catch::Contains(ep.pub));
    first.signal(SIGTERM);
    CHECK(first.wait(10.0) == std::optional<int>(0));
  }
}

TEST_CASE("record then replay through the executable publish the same poses", "[daemon][integration][cli]") {
  const auto dir = test::daemon_temp_dir("daemon_cli_record");
  const std::string rec = (dir / "run.e4rec").string();
  // configs/test-record.yaml: 6 s of sim as fast as possible, waiting for one subscriber.
  const auto ep = test::free_endpoints();
  Child tap1({kExe, "tap", "--endpoint", ep.pub, "--topic", "pose", "--json", "--timeout-s", "3"},
             (dir / "live.jsonl").string(), (dir / "tap1.err").string());
  Child record(
      {kExe, "record", "--config", "configs/test-record.yaml", "--out", rec, "--pub", ep.pub, "--control", ep.ctl},
      (dir / "rec.out").string(), (dir / "rec.err").string());
  const auto rrc = record.wait(60.0);
  REQUIRE(rrc);
  INFO("record stderr: " << test::read_text(dir / "rec.err"));
  CHECK(*rrc == 0);
  REQUIRE(tap1.wait(20.0) == std::optional<int>(0));

  // The replay takes the recorded config (wait_for_subscribers, stream settings; endpoints overridden).
  Child tap2({kExe, "tap", "--endpoint", ep.pub, "--topic", "pose", "--json", "--timeout-s", "3"},
             (dir / "replay.jsonl").string(), (dir / "tap2.err").string());
  Child replay({kExe, "replay", rec, "--speed", "0", "--pub", ep.pub, "--control", ep.ctl}, (dir / "rep.out").string(),
               (dir / "rep.err").string());
  const auto prc = replay.wait(60.0);
  REQUIRE(prc);
  INFO("replay stderr: " << test::read_text(dir / "rep.err"));
  CHECK(*prc == 0);
  REQUIRE(tap2.wait(20.0) == std::optional<int>(0));

  const auto live = json_lines(dir / "live.jsonl");
  const auto again = json_lines(dir / "replay.jsonl");
  std::cout << "cli: record published " << live.size() << " poses, replay " << again.size() << "\n";
  CHECK(live.size() >= 6 * 30 - 8);
  REQUIRE(again.size() == live.size());
  size_t diff = 0;
  for (size_t i = 0; i < live.size(); ++i) {
    diff += live[i]["frame_index"] != again[i]["frame_index"] ||
            live[i]["joint_positions_m"] != again[i]["joint_positions_m"] ||
            live[i]["local_quat_wxyz"] != again[i]["local_quat_wxyz"] ||
            live[i]["active_sensors"] != again[i]["active_sensors"];
  }
  CHECK(diff == 0);

  // The same file cut after its 32-byte header holds nothing to replay: an error, not a clean empty run.
  const std::string bytes = test::read_text(rec);
  const std::string cut = (dir / "header-only.e4rec").string();
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, 32);
  Child empty({kExe, "replay", cut, "--speed", "0", "--pub", ep.pub, "--control", ep.ctl}, (dir / "empty.out").string(),
              (dir / "empty.err").string());
  const auto erc = empty.wait(30.0);
  REQUIRE(erc);
  CHECK(*erc == 1);
  CHECK_THAT(test::read_text(dir / "empty.err"), Catch::Contains("header-only.e4rec: no intact record to replay"));
}

TEST_CASE("a recording daemon killed with SIGKILL leaves a readable file that replays", "[daemon][integration][cli]") {
  const auto dir = test::daemon_temp_dir("daemon_cli_crash");
  const std::string rec = (dir / "crash.e4rec").string();
  const auto ep = test::free_endpoints();
  Child record(
      {kExe, "record", "--config", "configs/test-serve.yaml", "--out", rec, "--pub", ep.pub, "--control", ep.ctl},
      (dir / "rec.out").string(), (dir / "rec.err").string());
  Child tap({kExe, "tap", "--endpoint", ep.pub, "--count", "45", "--timeout-s", "10"}, (dir / "tap.out").string(),
            (dir / "tap.err").string());
  REQUIRE(tap.wait(15.0) == std::optional<int>(0));  // ~1.5 s of poses: several chunks are on disk
  record.signal(SIGKILL);
  REQUIRE(record.wait(5.0) == std::optional<int>(-SIGKILL));

  replay::RecordingReader r(rec);
  size_t imu = 0;
  while (auto x = r.next()) imu += std::holds_alternative<stream::ImuSample>(*x);
  CHECK_FALSE(r.report().clean_end);  // no footer: it crashed
  CHECK(r.report().chunks >= 2);
  CHECK(imu >= 60 * 5);  // at least a second of five sensors at 60 Hz

  // ... and replays to its last whole chunk, exiting 0.
  Child replay({kExe, "replay", rec, "--speed", "0", "--pub", ep.pub, "--control", ep.ctl}, (dir / "rep.out").string(),
               (dir / "rep.err").string());
  const auto rc = replay.wait(30.0);
  REQUIRE(rc);
  INFO("replay stderr: " << test::read_text(dir / "rep.err"));
  CHECK(*rc == 0);
}

TEST_CASE("a recording daemon whose terminal hangs up (SIGHUP) stops cleanly and closes the file",
          "[daemon][integration][cli]") {
  const auto dir = test::daemon_temp_dir("daemon_cli_hup");
  const std::string rec = (dir / "hup.e4rec").string();
  const auto ep = test::free_endpoints();
  Child record(
      {kExe, "record", "--config", "configs/test-serve.yaml", "--out", rec, "--pub", ep.pub, "--control", ep.ctl},
      (dir / "rec.out").string(), (dir / "rec.err").string());
  Child tap({kExe, "tap", "--endpoint", ep.pub, "--count", "10", "--timeout-s", "10"}, (dir / "tap.out").string(),
            (dir / "tap.err").string());
  REQUIRE(tap.wait(15.0) == std::optional<int>(0));
  record.signal(SIGHUP);
  const auto rc = record.wait(10.0);
  REQUIRE(rc);
  INFO("record stderr: " << test::read_text(dir / "rec.err"));
  CHECK(*rc == 0);
  replay::RecordingReader r(rec);
  while (r.next()) {
  }
  CHECK(r.report().clean_end);  // the footer was written
}
