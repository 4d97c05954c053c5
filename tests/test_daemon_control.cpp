// ControlDispatcher: every message gets exactly one parseable Reply; malformed ones are counted by kind.
#include <catch2/catch.hpp>

#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "daemon/runtime/control.h"
#include "daemon/runtime/messages.h"
#include "proto/topics.h"

using namespace ego4o;
using runtime::ControlDispatcher;

namespace {

struct FakeHandler : runtime::ControlHandler {
  std::vector<std::string> calls;
  std::string fail_with;  // returned by every command when set
  bool throw_on_calibrate = false;
  uint32_t mask = 0x1f;
  std::string calibrate() override {
    if (throw_on_calibrate) throw std::runtime_error("boom");
    calls.push_back("calibrate");
    return fail_with;
  }
  std::string start_recording(const std::string& path) override {
    calls.push_back("start_recording:" + path);
    return fail_with;
  }
  std::string stop_recording() override {
    calls.push_back("stop_recording");
    return fail_with;
  }
  std::string set_description(const std::string& text) override {
    calls.push_back("set_description:" + text);
    return fail_with;
  }
  std::string set_active_sensors(uint32_t m) override {
    calls.push_back("set_active_sensors:" + std::to_string(m));
    if (fail_with.empty()) mask = m;
    return fail_with;
  }
  std::string shutdown() override {
    calls.push_back("shutdown");
    return fail_with;
  }
  v1::Status status() override {
    v1::Status s;
    s.set_enabled_sensors(mask);
    s.set_protocol_version(proto::kProtocolVersion);
    return s;
  }
};

v1::Reply handle(ControlDispatcher& d, const std::vector<std::string>& frames) {
  std::vector<std::string_view> views(frames.begin(), frames.end());
  const std::string bytes = d.handle(views);
  v1::Reply r;
  REQUIRE(r.ParseFromString(bytes));
  return r;
}

v1::Reply handle(ControlDispatcher& d, const v1::Request& req) { return handle(d, {req.SerializeAsString()}); }

}  // namespace

TEST_CASE("each command reaches the handler and is answered with its id and the status", "[daemon][control]") {
  FakeHandler h;
  ControlDispatcher d(h, 65536);
  v1::Request r;
  r.set_id(7);
  r.mutable_calibrate();
  auto rep = handle(d, r);
  CHECK(rep.ok());
  CHECK(rep.id() == 7);
  CHECK(rep.protocol_version() == proto::kProtocolVersion);
  CHECK(rep.has_status());

  r.set_id(8);
  r.mutable_start_recording()->set_path("/tmp/x.e4rec");
  CHECK(handle(d, r).ok());
  r.mutable_stop_recording();
  CHECK(handle(d, r).ok());
  r.mutable_set_description()->set_text("a person walks");
  CHECK(handle(d, r).ok());
  r.mutable_set_active_sensors()->set_mask(0b00110);
  rep = handle(d, r);
  CHECK(rep.ok());
  CHECK(rep.status().enabled_sensors() == 0b00110);  // the status after the command
  CHECK(rep.status().seq() == 0);                    // a reply's status is not on the status topic
  r.mutable_status();
  CHECK(handle(d, r).ok());
  r.mutable_shutdown();
  CHECK(handle(d, r).ok());
  CHECK(h.calls == std::vector<std::string>{"calibrate", "start_recording:/tmp/x.e4rec", "stop_recording",
                                            "set_description:a person walks", "set_active_sensors:6", "shutdown"});
  const auto c = d.counters();
  CHECK(c.requests == 7);
  CHECK(c.ok == 7);
  CHECK(c.failed == 0);
}

TEST_CASE("a refused command is ok = false with the handler's reason", "[daemon][control]") {
  FakeHandler h;
  h.fail_with = "no recording is running";
  ControlDispatcher d(h, 65536);
  v1::Request r;
  r.set_id(3);
  r.mutable_stop_recording();
  const auto rep = handle(d, r);
  CHECK_FALSE(rep.ok());
  CHECK(rep.id() == 3);
  CHECK(rep.error() == "no recording is running");
  CHECK(d.counters().failed == 1);
  CHECK(d.counters().parse_errors == 0);
}

TEST_CASE("a handler's error that is not UTF-8 still gives a reply every client can parse", "[daemon][control]") {
  FakeHandler h;
  h.fail_with = "cannot record: /data/caf\xe9/x.e4rec: No such file or directory";  // a Latin-1 directory name
  ControlDispatcher d(h, 65536);
  v1::Request r;
  r.mutable_start_recording()->set_path("/data/x.e4rec");
  const auto rep = handle(d, r);  // handle() parses the reply bytes, as a client does
  CHECK_FALSE(rep.ok());
  CHECK(rep.error() == "cannot record: /data/caf\xef\xbf\xbd/x.e4rec: No such file or directory");
}

TEST_CASE("a recording path holding a NUL byte is a bad argument, never passed on", "[daemon][control]") {
  FakeHandler h;
  ControlDispatcher d(h, 65536);
  v1::Request r;
  r.mutable_start_recording()->set_path(std::string("/tmp/a.e4rec\0/etc/passwd", 24));
  const auto rep = handle(d, r);
  CHECK_FALSE(rep.ok());
  CHECK_THAT(rep.error(), Catch::Contains("NUL"));
  CHECK(h.calls.empty());
  CHECK(d.counters().bad_argument == 1);
}

TEST_CASE("malformed messages are answered and counted by kind, never passed on", "[daemon][control]") {
  FakeHandler h;
  ControlDispatcher d(h, 1024);

  // Garbage: 0xff.. is an invalid tag (field number 0 / truncated varint), never a Request.
  auto rep = handle(d, {std::string("\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff", 11)});
  CHECK_FALSE(rep.ok());
  CHECK_THAT(rep.error(), Catch::Contains("not an ego4o.v1.Request"));
  CHECK(rep.has_status());  // the status still comes along

  // A Request without a command.
  v1::Request empty;
  empty.set_id(9);
  rep = handle(d, empty);
  CHECK_FALSE(rep.ok());
  CHECK(rep.id() == 9);
  CHECK_THAT(rep.error(), Catch::Contains("no command"));

  // Wrong frame counts.
  CHECK_FALSE(handle(d, std::vector<std::string>{}).ok());
  v1::Request st;
  st.mutable_status();
  rep = handle(d, {st.SerializeAsString(), st.SerializeAsString()});
  CHECK_FALSE(rep.ok());
  CHECK_THAT(rep.error(), Catch::Contains("one frame"));

  // Oversized (the limit is 1024 here).
  v1::Request big;
  big.mutable_set_description()->set_text(std::string(2000, 'x'));
  rep = handle(d, big);
  CHECK_FALSE(rep.ok());
  CHECK_THAT(rep.error(), Catch::Contains("max_request_bytes"));

  // Bad arguments: mask bits above the five locations; descriptions beyond 4096 bytes.
  v1::Request m;
  m.set_id(11);
  m.mutable_set_active_sensors()->set_mask(0x20);
  rep = handle(d, m);
  CHECK_FALSE(rep.ok());
  CHECK(rep.id() == 11);
  ControlDispatcher roomy(h, 1 << 20);
  v1::Request longtext;
  longtext.mutable_set_description()->set_text(std::string(5000, 'y'));
  CHECK_FALSE(handle(roomy, longtext).ok());

  // Invalid UTF-8 in a proto3 string is a parse error, not a description.
  v1::Request utf;
  utf.mutable_set_description()->set_text("ok");
  std::string bytes = utf.SerializeAsString();
  bytes[bytes.size() - 1] = '\xff';
  CHECK_FALSE(handle(d, {bytes}).ok());

  CHECK(h.calls.empty());  // nothing malformed reached the handler
  const auto c = d.counters();
  CHECK(c.parse_errors == 2);
  CHECK(c.empty_command == 1);
  CHECK(c.wrong_parts == 2);
  CHECK(c.oversized == 1);
  CHECK(c.bad_argument == 1);
  CHECK(roomy.counters().bad_argument == 1);
  CHECK(c.requests == 7);
  CHECK(c.ok == 0);
}

TEST_CASE("a handler that throws is an error reply, not a crash", "[daemon][control]") {
  FakeHandler h;
  h.throw_on_calibrate = true;
  ControlDispatcher d(h, 1024);
  v1::Request r;
  r.set_id(5);
  r.mutable_calibrate();
  const auto rep = handle(d, r);
  CHECK_FALSE(rep.ok());
  CHECK_THAT(rep.error(), Catch::Contains("boom"));
  CHECK(d.counters().internal_errors == 1);
}

TEST_CASE("random bytes always get exactly one parseable reply", "[daemon][control]") {
  FakeHandler h;
  ControlDispatcher d(h, 512);
  std::mt19937 rng(1234);
  const int n = 3000;
  for (int i = 0; i < n; ++i) {
    std::string b(rng() % 700, '\0');
    for (auto& ch : b) ch = static_cast<char>(rng());
    std::vector<std::string> frames{b};
    if (i % 7 == 0) frames.push_back("x");  // some multipart ones too
    const auto rep = handle(d, frames);
    if (!rep.ok()) CHECK_FALSE(rep.error().empty());
  }
  const auto c = d.counters();
  CHECK(c.requests == static_cast<uint64_t>(n));
  // Every message is accounted for exactly once.
  CHECK(c.ok + c.failed + c.parse_errors + c.empty_command + c.wrong_parts + c.oversized + c.bad_argument +
            c.internal_errors ==
        c.requests);
  CHECK(c.wrong_parts >= static_cast<uint64_t>(n / 7));
  CHECK(c.parse_errors > 0);
  CHECK(c.oversized > 0);
}

TEST_CASE("tap's summaries print a location this build does not know as its number", "[daemon][control]") {
  // Additive versioning lets a newer daemon send a new ImuLocation value; tap must not fail on it.
  v1::Status st;
  auto* known = st.add_sensors();
  known->set_location(v1::IMU_LOCATION_LW);
  auto* future = st.add_sensors();
  future->set_location(static_cast<v1::ImuLocation>(42));
  std::string text;
  REQUIRE_NOTHROW(text = runtime::status_summary(st));
  CHECK(text.find("\n  LW ") != std::string::npos);
  CHECK(text.find("\n  42 ") != std::string::npos);
  v1::ImuFrame f;
  f.add_readings()->set_location(static_cast<v1::ImuLocation>(42));
  REQUIRE_NOTHROW(text = runtime::imu_summary(f));
  CHECK(text.find(" 42:acc=") != std::string::npos);
}
