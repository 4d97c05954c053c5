// Small ZeroMQ helpers of the runtime: a socket monitor that counts handshake failures, endpoint lookup.
#pragma once

#include <zmq.hpp>

#include <string>

#include "daemon/runtime/control.h"

namespace ego4o::runtime {

// Attaches zmq_socket_monitor to `socket` and reads its events from a PAIR socket that the
// owner thread polls (pollable()); drain() reads every pending event and bumps `counters`.
// Created and used on the socket's own thread.
class SocketMonitor {
 public:
  SocketMonitor(zmq::context_t& ctx, zmq::socket_t& socket, SocketCounters& counters);
  ~SocketMonitor();
  SocketMonitor(const SocketMonitor&) = delete;
  SocketMonitor& operator=(const SocketMonitor&) = delete;

  zmq::socket_t& pollable() { return pair_; }
  void drain();

 private:
  zmq::socket_t& socket_;
  zmq::socket_t pair_;
  SocketCounters& counters_;
};

// The endpoint a socket is bound to (ZMQ_LAST_ENDPOINT): resolves tcp://host:0 and tcp://*:port.
std::string last_endpoint(zmq::socket_t& s);

}  // namespace ego4o::runtime
