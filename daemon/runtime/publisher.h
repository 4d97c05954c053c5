// The publisher thread: owns the PUB (XPUB) socket, numbers every topic, sends without blocking, counts refusals.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <variant>

#include "daemon/runtime/control.h"
#include "daemon/runtime/latency.h"
#include "pipeline/stream/ring_buffer.h"
#include "proto/ego4o.pb.h"

namespace zmq {
class context_t;
}

namespace ego4o::runtime {

using OutMessage = std::variant<v1::Pose, v1::ImuFrame, v1::Event>;

struct PublisherOptions {
  std::string endpoint = "tcp://127.0.0.1:5555";
  int send_hwm = 1000;
  bool nodrop = false;  // ZMQ_XPUB_NODROP (see Publisher)
  int linger_ms = 100;
  size_t queue_capacity = 4096;        // poses and IMU frames
  size_t event_queue_capacity = 1024;  // events, queued apart so that a pose backlog never drops them
  bool lossless = false;               // the queues block producers instead of dropping the oldest message
  double status_period_s = 1.0;
  bool record_latency = true;  // Pose.t_ns is on this machine's steady clock (not a replay or virtual clock)
};

struct PublisherCounters {
  uint64_t sent[4] = {0, 0, 0, 0};       // per topic: pose, imu, status, event: messages numbered (= the next seq)
  uint64_t delivered[4] = {0, 0, 0, 0};  // per topic: accepted by the socket (sent minus refused)
  uint64_t attempts = 0;                 // messages offered to the socket
  uint64_t refused = 0;                  // sends that failed (EAGAIN with ZMQ_DONTWAIT): Status.publish_drops
  uint64_t queue_drops = 0;              // dropped by the publisher queues' drop-oldest policy (both queues)
  uint64_t event_queue_drops = 0;        // of those, events (1024 queued unsent: the publisher is stuck)
  uint64_t subscriptions = 0;            // subscribe messages seen on the XPUB socket
  uint64_t unsubscriptions = 0;
};

// Threads hand messages over through push(), which assigns the per-topic seq (+1 per message, from 0)
// as it queues the message, so a message the queue drops later still leaves its gap. Poses and IMU
// frames share one BoundedQueue (drop-oldest counted, or blocking when lossless); events have their
// own, so that a backlog of poses never costs an event. The publisher thread sends the queued events
// first at each wake-up (within 20 ms), stamps Pose.publish_t_ns, records the sample->publish latency,
// and sends two frames (topic, payload) with ZMQ_DONTWAIT. Every status_period_s it also asks `make_status` for a
// Status (with the period closed: rates and latency percentiles over that period) and publishes it.
//
// Drops (docs/notes protocols.md: a PUB socket never blocks). The socket is an XPUB (a PUB that
// also shows subscriptions, so `publish.wait_for_subscribers` can hold the start until a client is
// connected); for senders it behaves as a PUB. Default (nodrop false): a subscriber at its
// high-water mark silently loses messages inside ZeroMQ, the others do not; zmq_send still
// succeeds, so `refused` stays 0 and that subscriber sees seq gaps: per-subscriber drops are
// invisible to the daemon (zmq_socket_monitor does not report them either). nodrop true
// (ZMQ_XPUB_NODROP): a send that would exceed any subscriber's HWM fails with EAGAIN instead; the
// daemon drops that message for everyone and counts it in `refused`, so every drop is counted, at
// the price that one slow subscriber costs all of them the message.
class Publisher {
 public:
  using StatusFn = std::function<v1::Status(bool close_period)>;

  // Binds now (throws zmq::error_t); the thread starts with start().
  Publisher(zmq::context_t& ctx, PublisherOptions opt, StatusFn make_status);
  ~Publisher();
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  // start() runs the thread with the gate closed: subscriptions are counted, nothing is sent yet
  // (what is pushed meanwhile waits in the queue). open() lets it publish; stop() opens it too.
  void start();
  void open();
  void push(OutMessage m);  // any thread; per-topic order is the order of the calls
  // Closes the queue: the thread publishes what is queued and one last status, then closes the
  // socket (linger_ms) and exits. Joins.
  void stop();

  PublisherCounters counters() const;
  LatencyTracker& latency() { return latency_; }
  const SocketCounters& socket_counters() const { return sockets_; }
  std::string endpoint() const;
  // The publishing thread ended on an error (a socket or monitor failure); the runtime then stops.
  bool failed() const { return failed_.load(std::memory_order_acquire); }

 private:
  void run(std::stop_token st);
  bool send(int topic, const std::string& payload);
  void read_subscriptions();
  void publish(OutMessage& m);
  void publish_status(bool close_period);

  struct Socket;
  std::unique_ptr<Socket> s_;
  PublisherOptions opt_;
  StatusFn make_status_;
  std::mutex push_mu_;  // seq and queue order agree per topic, whichever thread pushes
  stream::BoundedQueue<OutMessage> queue_;
  stream::BoundedQueue<OutMessage> events_;
  LatencyTracker latency_;
  SocketCounters sockets_;
  std::atomic<uint64_t> sent_[4];
  std::atomic<uint64_t> delivered_[4];
  std::atomic<bool> open_{false};
  std::atomic<bool> failed_{false};
  std::atomic<uint64_t> attempts_{0}, refused_{0}, subscriptions_{0}, unsubscriptions_{0};
  std::jthread thread_;
};

}  // namespace ego4o::runtime
