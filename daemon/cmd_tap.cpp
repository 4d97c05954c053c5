// `ego4o tap`: subscribe to a daemon and print poses, status, IMU frames or events (text or one JSON object per line).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <array>
#include <chrono>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>
#include <zmq.hpp>

#include "daemon/commands.h"
#include "daemon/runtime/messages.h"
#include "daemon/runtime/signals.h"
#include "proto/ego4o.pb.h"
#include "proto/topics.h"

namespace ego4o::daemon {

namespace {

struct TapArgs {
  std::string endpoint = "tcp://127.0.0.1:5555";
  std::vector<std::string> topics;
  uint64_t count = 0;
  bool json = false;
  double timeout_s = 0.0;
  int rcvhwm = 100000;
};

// Decodes one message; false (with a note on stderr) when the payload is not the topic's message.
template <typename M>
bool decode(const zmq::message_t& payload, M& out) {
  return out.ParseFromArray(payload.data(), static_cast<int>(payload.size()));
}

int run_tap(const TapArgs& a) {
  runtime::SignalWaiter signals;
  zmq::context_t ctx(1);
  zmq::socket_t sub(ctx, zmq::socket_type::sub);
  sub.set(zmq::sockopt::linger, 0);
  sub.set(zmq::sockopt::rcvhwm, a.rcvhwm);
  std::vector<std::string> topics = a.topics.empty() ? std::vector<std::string>{"pose"} : a.topics;
  for (const auto& t : topics) sub.set(zmq::sockopt::subscribe, t);
  try {
    sub.connect(a.endpoint);
  } catch (const zmq::error_t& e) {  // ZeroMQ says only "Invalid argument"
    std::cerr << fmt::format("{}: --endpoint {}: {} (expected tcp://HOST:PORT, ipc://PATH or inproc://NAME)\n", "tap",
                             a.endpoint, e.what());
    return 1;
  }

  std::map<std::string, uint64_t> next_seq;  // per topic: gaps mean lost messages (slow join, HWM)
  uint64_t received = 0;
  auto last_msg = std::chrono::steady_clock::now();
  zmq::pollitem_t items[] = {{sub.handle(), 0, ZMQ_POLLIN, 0}};
  while (a.count == 0 || received < a.count) {
    if (signals.wait(std::chrono::milliseconds(0))) break;
    zmq::poll(items, 1, std::chrono::milliseconds(100));
    if (!(items[0].revents & ZMQ_POLLIN)) {
      if (a.timeout_s > 0 && std::chrono::steady_clock::now() - last_msg > std::chrono::duration<double>(a.timeout_s)) {
        std::cerr << fmt::format("tap: nothing for {} s; giving up after {} message(s)\n", a.timeout_s, received);
        return a.count > 0 ? 3 : 0;
      }
      continue;
    }
    zmq::message_t topic_frame, payload;
    if (!sub.recv(topic_frame, zmq::recv_flags::dontwait)) continue;
    if (!topic_frame.more() || !sub.recv(payload, zmq::recv_flags::dontwait)) {
      std::cerr << "tap: a message without a payload frame; skipped\n";
      continue;
    }
    while (payload.more()) {  // a newer daemon may append frames: ignore them
      zmq::message_t extra;
      if (!sub.recv(extra, zmq::recv_flags::dontwait)) break;
      if (!extra.more()) break;
    }
    last_msg = std::chrono::steady_clock::now();
    const std::string topic = topic_frame.to_string();
    std::unique_ptr<google::protobuf::Message> msg;
    std::string text;
    if (topic == proto::kTopicPose) {
      auto m = std::make_unique<v1::Pose>();
      if (decode(payload, *m)) {
        text = runtime::pose_summary(*m);
        msg = std::move(m);
      }
    } else if (topic == proto::kTopicStatus) {
      auto m = std::make_unique<v1::Status>();
      if (decode(payload, *m)) {
        text = runtime::status_summary(*m);
        msg = std::move(m);
      }
    } else if (topic == proto::kTopicImu) {
      auto m = std::make_unique<v1::ImuFrame>();
      if (decode(payload, *m)) {
        text = runtime::imu_summary(*m);
        msg = std::move(m);
      }
    } else if (topic == proto::kTopicEvent) {
      auto m = std::make_unique<v1::Event>();
      if (decode(payload, *m)) {
        text = runtime::event_summary(*m);
        msg = std::move(m);
      }
    } else {
      continue;  // an unknown topic (readers tolerate them: docs/PROTOCOL.md "Versioning")
    }
    if (!msg) {
      std::cerr << fmt::format("tap: undecodable {} payload ({} bytes)\n", topic, payload.size());
      continue;
    }
    // seq is field 1 of every published message.
    const auto* seq_field = msg->GetDescriptor()->FindFieldByName("seq");
    const uint64_t seq = seq_field ? msg->GetReflection()->GetUInt64(*msg, seq_field) : 0;
    auto it = next_seq.find(topic);
    if (it != next_seq.end() && seq != it->second) {
      std::cerr << fmt::format("tap: {} seq {} after {}: {} lost\n", topic, seq, it->second - 1,
                               seq > it->second ? seq - it->second : 0);
    }
    next_seq[topic] = seq + 1;
    if (a.json) {
      auto j = runtime::message_to_json(*msg);
      j["topic"] = topic;
      std::cout << j.dump() << "\n";
    } else {
      std::cout << text << "\n";
    }
    std::cout.flush();
    if (!std::cout) return 0;  // the reader went away (`tap | head`): SIGPIPE is ignored, so stop here
    ++received;
  }
  return 0;
}

}  // namespace

void add_tap_command(CLI::App& app, int& rc) {
  auto* cmd = app.add_subcommand("tap", "Subscribe to a running daemon and print what it publishes");
  auto a = std::make_shared<TapArgs>();
  cmd->add_option("--endpoint", a->endpoint, "The daemon's PUB endpoint")->capture_default_str();
  cmd->add_option("--topic", a->topics, "pose | status | imu | event (repeatable; default pose)")
      ->check(CLI::IsMember({"pose", "status", "imu", "event"}));
  cmd->add_option("--count", a->count, "Exit after this many messages (0: until SIGINT/SIGTERM)");
  cmd->add_flag("--json", a->json, "One JSON object per line (proto field names, plus \"topic\")");
  cmd->add_option("--timeout-s", a->timeout_s,
                  "Give up after this long without a message (exit 3 if --count was not reached)")
      ->check(CLI::Range(0.0, 1e7));
  cmd->add_option("--rcvhwm", a->rcvhwm, "Receive high-water mark (messages; 0: no limit)")
      ->capture_default_str()
      ->check(CLI::Range(0, 100'000'000));
  cmd->callback([a, &rc] { rc = run_tap(*a); });
}

}  // namespace ego4o::daemon
