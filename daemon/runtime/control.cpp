// ControlDispatcher (validation, counters, one reply per message) and ControlServer (ROUTER with REP semantics).
#include "daemon/runtime/control.h"

#include <spdlog/spdlog.h>

#include <zmq.hpp>

#include "daemon/runtime/zmq_util.h"
#include "pipeline/core/utf8.h"
#include "proto/topics.h"

namespace ego4o::runtime {

ControlDispatcher::ControlDispatcher(ControlHandler& handler, size_t max_request_bytes)
    : handler_(handler), max_request_bytes_(max_request_bytes) {}

v1::Reply ControlDispatcher::error_reply(uint64_t id, std::string error, std::atomic<uint64_t>& counter) {
  counter.fetch_add(1, std::memory_order_relaxed);
  v1::Reply r;
  r.set_id(id);
  r.set_ok(false);
  r.set_error(core::to_valid_utf8(error));  // errors quote paths and OS messages
  return finish(std::move(r));
}

v1::Reply ControlDispatcher::finish(v1::Reply r) {
  r.set_protocol_version(proto::kProtocolVersion);
  try {
    *r.mutable_status() = handler_.status();
  } catch (const std::exception& e) {
    internal_errors_.fetch_add(1, std::memory_order_relaxed);
    spdlog::error("control: status failed: {}", e.what());
  }
  return r;
}

std::string ControlDispatcher::handle(const std::vector<std::string_view>& frames) {
  requests_.fetch_add(1, std::memory_order_relaxed);
  v1::Reply reply;
  if (frames.size() != 1) {
    reply = error_reply(0, "expected one frame holding a Request, got " + std::to_string(frames.size()), wrong_parts_);
  } else if (frames[0].size() > max_request_bytes_) {
    reply = error_reply(0,
                        "request of " + std::to_string(frames[0].size()) + " bytes exceeds max_request_bytes " +
                            std::to_string(max_request_bytes_),
                        oversized_);
  } else {
    v1::Request req;
    if (!req.ParseFromArray(frames[0].data(), static_cast<int>(frames[0].size()))) {
      reply = error_reply(0, "not an ego4o.v1.Request (" + std::to_string(frames[0].size()) + " bytes)", parse_errors_);
    } else {
      return execute_counted(req);
    }
  }
  return reply.SerializeAsString();
}

std::string ControlDispatcher::execute_counted(const v1::Request& req) { return execute(req).SerializeAsString(); }

v1::Reply ControlDispatcher::execute(const v1::Request& req) {
  const uint64_t id = req.id();
  std::string err;
  try {
    switch (req.command_case()) {
      case v1::Request::kStatus:
        break;
      case v1::Request::kCalibrate:
        err = handler_.calibrate();
        break;
      case v1::Request::kStartRecording:
        if (req.start_recording().path().size() > kMaxPathBytes) {
          return error_reply(id, "start_recording: path longer than 4096 bytes", bad_argument_);
        }
        if (req.start_recording().path().find('\0') != std::string::npos) {  // fopen would cut the path there
          return error_reply(id, "start_recording: path holds a NUL byte", bad_argument_);
        }
        err = handler_.start_recording(req.start_recording().path());
        break;
      case v1::Request::kStopRecording:
        err = handler_.stop_recording();
        break;
      case v1::Request::kSetDescription:
        if (req.set_description().text().size() > kMaxDescriptionBytes) {
          return error_reply(id, "set_description: text longer than 4096 bytes", bad_argument_);
        }
        err = handler_.set_description(req.set_description().text());
        break;
      case v1::Request::kSetActiveSensors:
        if (req.set_active_sensors().mask() & ~0x1fu) {
          return error_reply(id, "set_active_sensors: mask has bits above 4 (5 sensor locations: H LW RW LP RP)",
                             bad_argument_);
        }
        err = handler_.set_active_sensors(req.set_active_sensors().mask());
        break;
      case v1::Request::kShutdown:
        err = handler_.shutdown();
        break;
      case v1::Request::COMMAND_NOT_SET:
      default:
        return error_reply(id, "empty request: no command set (or one this daemon does not know)", empty_command_);
    }
  } catch (const std::exception& e) {
    spdlog::error("control: command failed: {}", e.what());
    return error_reply(id, std::string("internal error: ") + e.what(), internal_errors_);
  }
  v1::Reply r;
  r.set_id(id);
  if (err.empty()) {
    r.set_ok(true);
    ok_.fetch_add(1, std::memory_order_relaxed);
  } else {
    r.set_ok(false);
    r.set_error(core::to_valid_utf8(err));
    failed_.fetch_add(1, std::memory_order_relaxed);
  }
  return finish(std::move(r));
}

ControlCounters ControlDispatcher::counters() const {
  auto l = [](const std::atomic<uint64_t>& a) { return a.load(std::memory_order_relaxed); };
  return {l(requests_),    l(ok_),        l(failed_),       l(parse_errors_),   l(empty_command_),
          l(wrong_parts_), l(oversized_), l(bad_argument_), l(internal_errors_)};
}

// ---------------------------------------------------------------------------------------------

struct ControlServer::Sockets {
  zmq::context_t& ctx;
  zmq::socket_t router;
  Sockets(zmq::context_t& c) : ctx(c), router(c, zmq::socket_type::router) {}
};

ControlServer::ControlServer(zmq::context_t& ctx, const std::string& endpoint, ControlDispatcher& dispatcher)
    : s_(std::make_unique<Sockets>(ctx)), dispatcher_(dispatcher) {
  s_->router.set(zmq::sockopt::linger, 0);
  s_->router.set(zmq::sockopt::maxmsgsize, int64_t{16} << 20);
  s_->router.set(zmq::sockopt::sndtimeo, 0);
  s_->router.bind(endpoint);
}

ControlServer::~ControlServer() { stop(); }

std::string ControlServer::endpoint() const { return last_endpoint(s_->router); }

void ControlServer::start() {
  // An exception here (zmq::error_t from a socket or the monitor) must not reach std::terminate: the
  // runtime sees failed() and shuts down in order, closing the recording.
  thread_ = std::jthread([this](std::stop_token st) {
    try {
      run(st);
    } catch (const std::exception& e) {
      spdlog::error("control thread failed: {}", e.what());
      failed_.store(true, std::memory_order_release);
    }
  });
}

void ControlServer::stop() {
  if (thread_.joinable()) {
    thread_.request_stop();
    thread_.join();
  }
  if (s_) s_->router.close();
}

// A ROUTER socket with the REP envelope rules, instead of REP itself: REQ clients see exactly REP
// behaviour (one reply per request, the envelope echoed), but there is no state machine to wedge
// when a peer misbehaves (a DEALER that never reads its replies, a send that fails), because a
// ROUTER drops a reply to a gone or full peer and goes on receiving.
void ControlServer::run(std::stop_token st) {
  SocketMonitor monitor(s_->ctx, s_->router, sockets_);
  zmq::pollitem_t items[] = {{s_->router.handle(), 0, ZMQ_POLLIN, 0}, {monitor.pollable().handle(), 0, ZMQ_POLLIN, 0}};
  while (!st.stop_requested()) {
    try {
      zmq::poll(items, 2, std::chrono::milliseconds(100));
    } catch (const zmq::error_t& e) {
      if (e.num() == EINTR) continue;
      spdlog::error("control: poll failed: {}", e.what());
      failed_.store(true, std::memory_order_release);
      break;
    }
    if (items[1].revents & ZMQ_POLLIN) monitor.drain();
    if (!(items[0].revents & ZMQ_POLLIN)) continue;
    std::vector<zmq::message_t> parts;
    size_t frames_dropped = 0;
    while (true) {  // one whole message: ZeroMQ delivers all frames of a multipart message at once
      zmq::message_t m;
      if (!s_->router.recv(m, zmq::recv_flags::dontwait)) break;
      const bool more = m.more();
      // A well-formed request is an identity, a few routing frames, a delimiter and one body frame. The
      // rest of a longer message is received and freed at once rather than held.
      if (parts.size() < kMaxFrames) {
        parts.push_back(std::move(m));
      } else {
        ++frames_dropped;
      }
      if (!more) break;
    }
    if (parts.empty()) continue;
    // Envelope: the peer identity, then (REQ peers) routing frames up to an empty delimiter.
    size_t body = 1;
    for (size_t i = 1; i < parts.size(); ++i) {
      if (parts[i].size() == 0) {
        body = i + 1;
        break;
      }
    }
    std::vector<std::string_view> frames;
    for (size_t i = body; i < parts.size(); ++i) frames.emplace_back(parts[i].data<char>(), parts[i].size());
    if (frames_dropped > 0) frames.resize(std::max<size_t>(frames.size(), 2));  // wrong parts, whatever is left
    const std::string reply = dispatcher_.handle(frames);
    bool sent = true;
    for (size_t i = 0; i < body && sent; ++i) {
      sent =
          s_->router
              .send(zmq::buffer(parts[i].data(), parts[i].size()), zmq::send_flags::sndmore | zmq::send_flags::dontwait)
              .has_value();
    }
    if (sent) sent = s_->router.send(zmq::buffer(reply), zmq::send_flags::dontwait).has_value();
    if (!sent) spdlog::warn("control: a reply could not be sent (peer gone or not reading); dropped");
  }
}

}  // namespace ego4o::runtime
