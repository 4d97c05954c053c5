// Publisher thread: XPUB socket, per-topic sequence numbers, DONTWAIT sends, periodic status.
#include "daemon/runtime/publisher.h"

#include <spdlog/spdlog.h>

#include <iterator>
#include <type_traits>

#include <zmq.hpp>

#include "daemon/runtime/zmq_util.h"
#include "pipeline/core/clock.h"
#include "proto/topics.h"

namespace ego4o::runtime {

namespace {

constexpr std::string_view kTopics[4] = {proto::kTopicPose, proto::kTopicImu, proto::kTopicStatus, proto::kTopicEvent};
enum TopicIndex { kPose = 0, kImu = 1, kStatus = 2, kEvent = 3 };

// The variant's alternatives in variant order (Pose, ImuFrame, Event): its topic index.
constexpr TopicIndex kTopicOf[] = {kPose, kImu, kEvent};
TopicIndex topic_of(const OutMessage& m) { return kTopicOf[m.index()]; }
static_assert(std::variant_size_v<OutMessage> == std::size(kTopicOf) &&
              std::is_same_v<std::variant_alternative_t<0, OutMessage>, v1::Pose> &&
              std::is_same_v<std::variant_alternative_t<1, OutMessage>, v1::ImuFrame> &&
              std::is_same_v<std::variant_alternative_t<2, OutMessage>, v1::Event>);

}  // namespace

struct Publisher::Socket {
  zmq::context_t& ctx;
  zmq::socket_t xpub;
  explicit Socket(zmq::context_t& c) : ctx(c), xpub(c, zmq::socket_type::xpub) {}
};

Publisher::Publisher(zmq::context_t& ctx, PublisherOptions opt, StatusFn make_status)
    : s_(std::make_unique<Socket>(ctx)),
      opt_(std::move(opt)),
      make_status_(std::move(make_status)),
      queue_(opt_.queue_capacity, opt_.lossless ? stream::Overflow::kBlock : stream::Overflow::kDropOldest),
      events_(opt_.event_queue_capacity, opt_.lossless ? stream::Overflow::kBlock : stream::Overflow::kDropOldest) {
  for (auto& s : sent_) s.store(0);
  for (auto& s : delivered_) s.store(0);
  auto& x = s_->xpub;
  x.set(zmq::sockopt::sndhwm, opt_.send_hwm);
  x.set(zmq::sockopt::linger, opt_.linger_ms);
  x.set(zmq::sockopt::xpub_verbose, 1);  // every subscribe message, so wait_for_subscribers counts clients
  x.set(zmq::sockopt::xpub_nodrop, opt_.nodrop ? 1 : 0);
  x.set(zmq::sockopt::maxmsgsize, int64_t{4096});  // subscriptions are short; a peer sending more is dropped
  x.bind(opt_.endpoint);
}

Publisher::~Publisher() { stop(); }

std::string Publisher::endpoint() const { return last_endpoint(s_->xpub); }

void Publisher::start() {
  // An exception here (zmq::error_t from a socket or the monitor) must not reach std::terminate: the
  // runtime sees failed() and shuts down in order, closing the recording.
  thread_ = std::jthread([this](std::stop_token st) {
    try {
      run(st);
    } catch (const std::exception& e) {
      spdlog::error("publisher thread failed: {}", e.what());
      failed_.store(true, std::memory_order_release);
      queue_.close();  // a blocking (deterministic) producer must not wait forever for this thread
      events_.close();
    }
  });
}

void Publisher::open() { open_.store(true); }

void Publisher::push(OutMessage m) {
  const TopicIndex topic = topic_of(m);
  std::lock_guard lock(push_mu_);
  const uint64_t seq = sent_[topic].fetch_add(1, std::memory_order_relaxed);
  std::visit([seq](auto& msg) { msg.set_seq(seq); }, m);
  (topic == kEvent ? events_ : queue_).push(std::move(m));
}

void Publisher::stop() {
  open_.store(true);
  queue_.close();
  events_.close();
  if (thread_.joinable()) thread_.join();
  if (s_) s_->xpub.close();
}

bool Publisher::send(int topic, const std::string& payload) {
  attempts_.fetch_add(1, std::memory_order_relaxed);
  auto& x = s_->xpub;
  // The high-water mark is checked when a message starts (libzmq counts whole messages), so once
  // the topic frame is accepted the payload frame is too.
  const auto t = x.send(zmq::buffer(kTopics[topic].data(), kTopics[topic].size()),
                        zmq::send_flags::sndmore | zmq::send_flags::dontwait);
  if (!t) {
    refused_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  if (!x.send(zmq::buffer(payload), zmq::send_flags::dontwait)) {
    refused_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  delivered_[topic].fetch_add(1, std::memory_order_relaxed);
  return true;
}

void Publisher::read_subscriptions() {
  while (true) {
    zmq::message_t m;
    if (!s_->xpub.recv(m, zmq::recv_flags::dontwait)) return;
    if (m.size() >= 1) {
      const auto b = static_cast<const uint8_t*>(m.data())[0];
      if (b == 1) subscriptions_.fetch_add(1, std::memory_order_relaxed);
      if (b == 0) unsubscriptions_.fetch_add(1, std::memory_order_relaxed);
    }
  }
}

void Publisher::publish(OutMessage& m) {
  const TopicIndex topic = topic_of(m);
  std::visit(
      [&](auto& msg) {
        using T = std::decay_t<decltype(msg)>;
        if constexpr (std::is_same_v<T, v1::Pose>) {
          const int64_t now = core::now_ns();
          msg.set_publish_t_ns(now);
          if (opt_.record_latency) latency_.record_ns(now - msg.t_ns());
        }
        send(topic, msg.SerializeAsString());
      },
      m);
}

void Publisher::publish_status(bool close_period) {
  v1::Status st;
  try {
    st = make_status_(close_period);
  } catch (const std::exception& e) {
    spdlog::error("publisher: status failed: {}", e.what());
    return;
  }
  st.set_seq(sent_[kStatus].fetch_add(1, std::memory_order_relaxed));
  send(kStatus, st.SerializeAsString());
}

void Publisher::run(std::stop_token) {
  SocketMonitor monitor(s_->ctx, s_->xpub, sockets_);
  const auto period = std::chrono::nanoseconds(core::s_to_ns(opt_.status_period_s));
  while (!open_.load()) {  // the gate (wait_for_subscribers): count subscriptions, send nothing
    read_subscriptions();
    monitor.drain();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  auto next_status = std::chrono::steady_clock::now() + period;
  while (true) {
    read_subscriptions();
    monitor.drain();
    const auto now = std::chrono::steady_clock::now();
    if (now >= next_status) {
      publish_status(true);
      next_status += period;
      if (next_status < now) next_status = now + period;  // after a stall, no burst of statuses
    }
    while (auto e = events_.try_pop()) publish(*e);
    const auto wait = std::min<std::chrono::steady_clock::duration>(next_status - now, std::chrono::milliseconds(20));
    auto m = queue_.pop_for(wait);
    if (m) {
      publish(*m);
      while (auto more = queue_.try_pop()) publish(*more);  // a burst in one wake-up
    } else if (queue_.finished() && events_.finished()) {
      break;
    }
  }
  publish_status(false);  // the final state, e.g. recording stopped
  read_subscriptions();
  monitor.drain();
}

PublisherCounters Publisher::counters() const {
  PublisherCounters c;
  for (int i = 0; i < 4; ++i) {
    c.sent[i] = sent_[i].load(std::memory_order_relaxed);
    c.delivered[i] = delivered_[i].load(std::memory_order_relaxed);
  }
  c.attempts = attempts_.load(std::memory_order_relaxed);
  c.refused = refused_.load(std::memory_order_relaxed);
  c.event_queue_drops = events_.counters().dropped;
  c.queue_drops = queue_.counters().dropped + c.event_queue_drops;
  c.subscriptions = subscriptions_.load(std::memory_order_relaxed);
  c.unsubscriptions = unsubscriptions_.load(std::memory_order_relaxed);
  return c;
}

}  // namespace ego4o::runtime
