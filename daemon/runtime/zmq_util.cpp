// SocketMonitor (handshake failures, accepts, disconnects) and last_endpoint.
#include "daemon/runtime/zmq_util.h"

#include <fmt/format.h>
#include <zmq.h>

#include <cstring>

namespace ego4o::runtime {

SocketMonitor::SocketMonitor(zmq::context_t& ctx, zmq::socket_t& socket, SocketCounters& counters)
    : socket_(socket), pair_(ctx, zmq::socket_type::pair), counters_(counters) {
  // A name unique in the context without global state: the socket's address.
  const std::string ep = fmt::format("inproc://ego4o-monitor-{}", static_cast<const void*>(socket.handle()));
  const int events = ZMQ_EVENT_ACCEPTED | ZMQ_EVENT_DISCONNECTED | ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL |
                     ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL | ZMQ_EVENT_HANDSHAKE_FAILED_AUTH;
  if (zmq_socket_monitor(socket.handle(), ep.c_str(), events) != 0) throw zmq::error_t();
  pair_.set(zmq::sockopt::linger, 0);
  pair_.connect(ep);
}

SocketMonitor::~SocketMonitor() { zmq_socket_monitor(socket_.handle(), nullptr, 0); }

void SocketMonitor::drain() {
  while (true) {
    zmq::message_t ev;
    if (!pair_.recv(ev, zmq::recv_flags::dontwait)) return;
    // Frame 1: u16 event id + u32 value (native byte order); frame 2: the peer's endpoint.
    uint16_t id = 0;
    if (ev.size() >= sizeof(id)) std::memcpy(&id, ev.data(), sizeof(id));
    while (pair_.get(zmq::sockopt::rcvmore)) {
      zmq::message_t rest;
      if (!pair_.recv(rest, zmq::recv_flags::dontwait)) break;
    }
    switch (id) {
      case ZMQ_EVENT_ACCEPTED:
        counters_.accepted.fetch_add(1, std::memory_order_relaxed);
        break;
      case ZMQ_EVENT_DISCONNECTED:
        counters_.disconnected.fetch_add(1, std::memory_order_relaxed);
        break;
      case ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL:
      case ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL:
      case ZMQ_EVENT_HANDSHAKE_FAILED_AUTH:
        counters_.handshake_failures.fetch_add(1, std::memory_order_relaxed);
        break;
      default:
        break;
    }
  }
}

std::string last_endpoint(zmq::socket_t& s) { return s.get(zmq::sockopt::last_endpoint); }

}  // namespace ego4o::runtime
