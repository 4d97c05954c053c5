// `ego4o control`: one command to a running daemon's control socket (docs/PROTOCOL.md "Control"), its reply printed.
#include <fmt/format.h>

#include <chrono>
#include <functional>
#include <iostream>
#include <memory>
#include <string>
#include <zmq.hpp>

#include "daemon/commands.h"
#include "daemon/runtime/messages.h"
#include "pipeline/core/imu_location.h"
#include "proto/ego4o.pb.h"
#include "proto/topics.h"

namespace ego4o::daemon {

namespace {

struct ControlArgs {
  std::string endpoint = "tcp://127.0.0.1:5556";
  double timeout_s = 5.0;
  bool json = false;
  std::string path;     // start-recording
  std::string text;     // describe
  std::string sensors;  // sensors
};

// "H,LW,RW" (or '+' between them), "all", "none" -> a location mask.
core::ImuMask parse_sensor_list(const std::string& list) {
  if (list == "all") return core::kAllImus;
  if (list == "none") return 0;
  core::ImuMask mask = 0;
  size_t b = 0;
  while (b <= list.size()) {
    const size_t e = list.find_first_of(",+", b);
    const std::string code = list.substr(b, e == std::string::npos ? std::string::npos : e - b);
    const auto loc = core::parse_imu_location(code);
    if (!loc) {
      throw CLI::ValidationError("sensors", "'" + code + "' is not a location (H, LW, RW, LP, RP, or all / none)");
    }
    mask |= 1u << core::index_of(*loc);
    if (e == std::string::npos) break;
    b = e + 1;
  }
  return mask;
}

// Sends one request and waits for its reply: 0 ok, 1 the daemon refused it, 3 no reply in time.
int send_request(const ControlArgs& a, v1::Request req) {
  zmq::context_t ctx(1);
  zmq::socket_t sock(ctx, zmq::socket_type::req);
  sock.set(zmq::sockopt::linger, 0);
  try {
    sock.connect(a.endpoint);
  } catch (const zmq::error_t& e) {
    std::cerr << fmt::format("{}: --endpoint {}: {} (expected tcp://HOST:PORT, ipc://PATH or inproc://NAME)\n",
                             "control", a.endpoint, e.what());
    return 1;
  }
  // The id lets a reply be matched to its request; a fresh socket per call never sees an old one, but the
  // daemon echoes it, and a client that reuses this code with a long-lived socket needs it.
  req.set_id(static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()));
  req.set_protocol_version(proto::kProtocolVersion);
  const std::string bytes = req.SerializeAsString();
  (void)sock.send(zmq::buffer(bytes), zmq::send_flags::none);
  zmq::pollitem_t items[] = {{sock.handle(), 0, ZMQ_POLLIN, 0}};
  zmq::poll(items, 1, std::chrono::milliseconds(static_cast<int64_t>(a.timeout_s * 1000.0)));
  if (!(items[0].revents & ZMQ_POLLIN)) {
    std::cerr << fmt::format("control: no reply from {} within {} s (is the daemon running, on that endpoint?)\n",
                             a.endpoint, a.timeout_s);
    return 3;
  }
  zmq::message_t msg;
  (void)sock.recv(msg);
  v1::Reply rep;
  if (!rep.ParseFromArray(msg.data(), static_cast<int>(msg.size()))) {
    std::cerr << fmt::format("control: the reply ({} bytes) is not an ego4o Reply\n", msg.size());
    return 1;
  }
  if (rep.id() != req.id()) {
    std::cerr << fmt::format("control: the reply answers request {}, not {}\n", rep.id(), req.id());
    return 1;
  }
  if (a.json) {
    std::cout << runtime::message_to_json(rep).dump() << "\n";
  } else {
    std::cout << (rep.ok() ? "ok" : "refused: " + rep.error()) << "\n";
    if (rep.has_status()) std::cout << runtime::status_summary(rep.status()) << "\n";
  }
  if (!rep.ok()) {
    if (a.json) std::cerr << "control: " << rep.error() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

void add_control_command(CLI::App& app, int& rc) {
  auto* ctl = app.add_subcommand("control", "Send one command to a running daemon's control socket, print the reply");
  ctl->require_subcommand(1);
  auto a = std::make_shared<ControlArgs>();
  ctl->add_option("--endpoint", a->endpoint, "The daemon's control endpoint (publish.control_endpoint)");
  ctl->add_option("--timeout-s", a->timeout_s, "Give up after this long without a reply (exit 3)")
      ->check(CLI::Range(0.001, 3600.0));
  ctl->add_flag("--json", a->json, "Print the whole Reply as one JSON object (proto field names)");

  ctl->fallthrough();  // `control status --endpoint X` as well as `control --endpoint X status`

  // Each command fills its request; the reply decides the exit status.
  const auto on = [a, &rc](CLI::App* sub, std::function<void(v1::Request&)> fill) {
    sub->callback([a, &rc, fill] {
      v1::Request req;
      fill(req);
      rc = send_request(*a, std::move(req));
    });
  };
  on(ctl->add_subcommand("status", "The daemon's status (a poll)"), [](v1::Request& r) { r.mutable_status(); });
  on(ctl->add_subcommand("calibrate", "Wait for the calibration pose, then calibrate (the outcome is an event)"),
     [](v1::Request& r) { r.mutable_calibrate(); });
  auto* start = ctl->add_subcommand("start-recording", "Start recording every raw input");
  start->add_option("path", a->path,
                    "File on the daemon's machine (default: a timestamped name in record.dir); never overwritten");
  on(start, [a](v1::Request& r) { r.mutable_start_recording()->set_path(a->path); });
  on(ctl->add_subcommand("stop-recording", "Stop the recording; the reply comes once the file is complete"),
     [](v1::Request& r) { r.mutable_stop_recording(); });
  auto* describe = ctl->add_subcommand("describe", "Set the motion description (what the wearer does)");
  describe->add_option("text", a->text, "The description (UTF-8, at most 4096 bytes; \"\" clears it)")->required();
  on(describe, [a](v1::Request& r) { r.mutable_set_description()->set_text(a->text); });
  auto* sensors = ctl->add_subcommand("sensors", "Set the sensors the model uses; the others count as absent");
  sensors->add_option("list", a->sensors, "Locations such as H,LW,RW (or LW+RW), all, none")->required();
  on(sensors, [a](v1::Request& r) { r.mutable_set_active_sensors()->set_mask(parse_sensor_list(a->sensors)); });
  on(ctl->add_subcommand("shutdown", "Stop the daemon in order (the reply comes first)"),
     [](v1::Request& r) { r.mutable_shutdown(); });
}

}  // namespace ego4o::daemon
