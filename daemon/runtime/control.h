// The control API: a dispatcher from request bytes to reply bytes (socket-free, unit-tested) and the REP server thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "proto/ego4o.pb.h"

namespace zmq {
class context_t;
}

namespace ego4o::runtime {

// What the commands act on (the runtime). Each returns an error message, empty on success.
class ControlHandler {
 public:
  virtual ~ControlHandler() = default;
  virtual std::string calibrate() = 0;
  virtual std::string start_recording(const std::string& path) = 0;
  virtual std::string stop_recording() = 0;
  virtual std::string set_description(const std::string& text) = 0;
  virtual std::string set_active_sensors(uint32_t mask) = 0;
  virtual std::string shutdown() = 0;  // replies first; the runtime stops afterwards
  virtual v1::Status status() = 0;     // the daemon's status now (after the command)
};

// Counters of what the control socket received; all are also in Status.errors as
// control_<name> (docs/DAEMON.md).
struct ControlCounters {
  uint64_t requests = 0;         // messages received (well-formed or not)
  uint64_t ok = 0;               // replies with ok = true
  uint64_t failed = 0;           // well-formed commands the handler refused (ok = false)
  uint64_t parse_errors = 0;     // not a Request (garbage bytes)
  uint64_t empty_command = 0;    // a Request with no command set (or one this version does not know)
  uint64_t wrong_parts = 0;      // not exactly one frame
  uint64_t oversized = 0;        // longer than max_request_bytes
  uint64_t bad_argument = 0;     // e.g. a mask with bits above 4, an oversized description
  uint64_t internal_errors = 0;  // the handler threw (a bug; answered, never a crash)
};

// Turns one received message (all its frames) into the serialized Reply to send back: exactly one
// reply for every message, ok or not, so a REP socket never waits for a reply that will not come.
// Thread-safe counters; handle() itself is called from the control thread only.
class ControlDispatcher {
 public:
  static constexpr size_t kMaxDescriptionBytes = 4096;
  static constexpr size_t kMaxPathBytes = 4096;

  ControlDispatcher(ControlHandler& handler, size_t max_request_bytes);

  std::string handle(const std::vector<std::string_view>& frames);
  // As handle() for a Request already decoded (tests, and an in-process caller).
  v1::Reply execute(const v1::Request& req);

  ControlCounters counters() const;

 private:
  std::string execute_counted(const v1::Request& req);
  v1::Reply error_reply(uint64_t id, std::string error, std::atomic<uint64_t>& counter);
  v1::Reply finish(v1::Reply r);

  ControlHandler& handler_;
  size_t max_request_bytes_;
  std::atomic<uint64_t> requests_{0}, ok_{0}, failed_{0}, parse_errors_{0}, empty_command_{0}, wrong_parts_{0},
      oversized_{0}, bad_argument_{0}, internal_errors_{0};
};

// Socket-level counters of the control and publish sockets, from zmq_socket_monitor: peers whose
// ZMTP handshake failed (garbage on the TCP port, a wrong protocol) are dropped by ZeroMQ itself.
struct SocketCounters {
  std::atomic<uint64_t> handshake_failures{0};
  std::atomic<uint64_t> accepted{0};
  std::atomic<uint64_t> disconnected{0};
};

// The control socket on its own thread: receive (polling, so a stop is seen within 100 ms), dispatch,
// reply. ZMQ_MAXMSGSIZE (16 MiB) is a memory guard: ZeroMQ drops a peer that sends more (not
// counted); requests between max_request_bytes and that are answered with an error and counted.
class ControlServer {
 public:
  // Binds `endpoint` now (throws zmq::error_t naming nothing; the runtime adds the endpoint).
  ControlServer(zmq::context_t& ctx, const std::string& endpoint, ControlDispatcher& dispatcher);
  ~ControlServer();
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  void start();
  void stop();  // joins; the socket is closed with linger 0
  const SocketCounters& socket_counters() const { return sockets_; }
  std::string endpoint() const;  // the bound endpoint (resolved port for tcp://...:0)
  // The control thread ended on an error (a socket or monitor failure); the runtime then stops.
  bool failed() const { return failed_.load(std::memory_order_acquire); }

 private:
  static constexpr size_t kMaxFrames = 16;  // frames of one message kept for the envelope and the body
  void run(std::stop_token st);
  struct Sockets;
  std::unique_ptr<Sockets> s_;
  ControlDispatcher& dispatcher_;
  SocketCounters sockets_;
  std::atomic<bool> failed_{false};
  std::jthread thread_;
};

}  // namespace ego4o::runtime
