// Thread hand-off containers: the per-sensor drop-oldest ring and a bounded blocking queue with end of stream.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <stop_token>
#include <vector>

namespace ego4o::stream {

struct QueueCounters {
  uint64_t pushed = 0;   // values offered by producers (including those dropped)
  uint64_t popped = 0;   // values handed to consumers
  uint64_t dropped = 0;  // values lost to the overflow policy
};

// Fixed-capacity ring (T default-constructible) for one sensor's samples: a driver thread pushes, the pipeline thread
// pops (STYLE.md: "drop-oldest for live data, counted"). When full, a push overwrites the oldest value, so the newest
// data always gets through and a stalled consumer costs memory of `capacity` only.
//
// Why a mutex and not a lock-free SPSC ring: drop-oldest means the producer must move the
// consumer's read index, and the slot it overwrites may be the one the consumer is copying; a
// lock-free version needs a seqlock (torn reads of non-trivial T are undefined behaviour) or a
// CAS on both indices plus a spin, for no gain at these rates. A sensor pushes at most ~1 kHz, each
// critical section is one O(1) move with no allocation, and the consumer drains all values under
// one lock per model frame (drain()), so the lock is almost never contended (~20 ns uncontended),
// against a 33 ms frame. Being a mutex, it is also safe with several producers (e.g. a driver that
// serves two sensors from two threads), though the intended use is one producer, one consumer.
template <typename T>
class DropOldestRing {
 public:
  explicit DropOldestRing(size_t capacity) : slots_(capacity) {
    if (capacity == 0) throw std::invalid_argument("DropOldestRing: capacity must be > 0");
  }
  DropOldestRing(const DropOldestRing&) = delete;
  DropOldestRing& operator=(const DropOldestRing&) = delete;

  // Never waits for the consumer beyond one O(1) move. Returns true when the oldest value was
  // dropped to make room (counted in counters().dropped).
  bool push(T value) {
    std::lock_guard lock(mu_);
    ++counters_.pushed;
    bool dropped = false;
    if (size_ == slots_.size()) {  // full: the oldest slot is the one we write next
      head_ = next(head_);
      --size_;
      ++counters_.dropped;
      dropped = true;
    }
    slots_[index(size_)] = std::move(value);
    ++size_;
    return dropped;
  }

  std::optional<T> pop() {
    std::lock_guard lock(mu_);
    if (size_ == 0) return std::nullopt;
    std::optional<T> v(std::move(slots_[head_]));
    head_ = next(head_);
    --size_;
    ++counters_.popped;
    return v;
  }

  // Moves up to `max` values, oldest first, to the end of `out` under one lock; returns how many.
  size_t drain(std::vector<T>& out, size_t max = std::numeric_limits<size_t>::max()) {
    std::lock_guard lock(mu_);
    const size_t n = size_ < max ? size_ : max;
    for (size_t i = 0; i < n; ++i) {
      out.push_back(std::move(slots_[head_]));
      head_ = next(head_);
    }
    size_ -= n;
    counters_.popped += n;
    return n;
  }

  void clear() {
    std::lock_guard lock(mu_);
    head_ = 0;
    size_ = 0;
  }

  size_t capacity() const { return slots_.size(); }
  size_t size() const {
    std::lock_guard lock(mu_);
    return size_;
  }
  bool empty() const { return size() == 0; }
  QueueCounters counters() const {
    std::lock_guard lock(mu_);
    return counters_;
  }

 private:
  size_t next(size_t i) const { return i + 1 == slots_.size() ? 0 : i + 1; }
  size_t index(size_t offset) const {  // slot `offset` places after the head
    const size_t i = head_ + offset;
    return i >= slots_.size() ? i - slots_.size() : i;
  }

  mutable std::mutex mu_;
  std::vector<T> slots_;
  size_t head_ = 0;  // oldest value
  size_t size_ = 0;
  QueueCounters counters_;
};

// What a full BoundedQueue does with a push.
enum class Overflow {
  kBlock,       // the producer waits for room (hand-offs that must not lose data: recording, control)
  kDropOldest,  // live data: the oldest queued value is dropped, counted
  kDropNewest,  // the new value is refused, counted (the producer keeps what it has)
};

// A bounded multi-producer multi-consumer queue with a stated capacity, an overflow policy and an
// end of stream (basalt's habit): close() lets consumers drain what is queued and then receive
// nullopt; pushes after close() fail. Blocking calls also return when their stop_token is
// requested (std::jthread), so a shutdown never hangs on a queue.
template <typename T>
class BoundedQueue {
 public:
  BoundedQueue(size_t capacity, Overflow policy) : capacity_(capacity), policy_(policy) {
    if (capacity == 0) throw std::invalid_argument("BoundedQueue: capacity must be > 0");
    slots_.reserve(capacity);
  }
  BoundedQueue(const BoundedQueue&) = delete;
  BoundedQueue& operator=(const BoundedQueue&) = delete;

  // Returns whether `value` was queued: false after close(), on stop, or when kDropNewest refused it.
  // With kBlock it waits for room; the other policies never wait.
  bool push(T value, std::stop_token stop = {}) {
    std::unique_lock lock(mu_);
    if (closed_) return false;
    ++counters_.pushed;
    if (count_ == capacity_) {
      switch (policy_) {
        case Overflow::kDropNewest:
          ++counters_.dropped;
          return false;
        case Overflow::kDropOldest:
          pop_front_locked();
          ++counters_.dropped;
          break;
        case Overflow::kBlock:
          not_full_.wait(lock, stop, [&] { return closed_ || count_ < capacity_; });
          if (closed_ || count_ == capacity_) {  // closed or stopped while waiting
            --counters_.pushed;
            return false;
          }
          break;
      }
    }
    push_back_locked(std::move(value));
    lock.unlock();
    not_empty_.notify_one();
    return true;
  }

  // Never waits, whatever the policy: false when closed or full (a kDropOldest queue still drops).
  bool try_push(T value) {
    std::unique_lock lock(mu_);
    if (closed_) return false;
    ++counters_.pushed;
    if (count_ == capacity_) {
      ++counters_.dropped;
      if (policy_ != Overflow::kDropOldest) return false;
      pop_front_locked();
    }
    push_back_locked(std::move(value));
    lock.unlock();
    not_empty_.notify_one();
    return true;
  }

  // Waits for a value. nullopt means end of stream (closed and drained) or a stop request.
  std::optional<T> pop(std::stop_token stop = {}) {
    std::unique_lock lock(mu_);
    not_empty_.wait(lock, stop, [&] { return closed_ || count_ > 0; });
    return take_locked(lock);
  }

  // As pop(), but gives up after `timeout` (nullopt; check closed() to tell end of stream apart).
  template <typename Rep, typename Period>
  std::optional<T> pop_for(std::chrono::duration<Rep, Period> timeout, std::stop_token stop = {}) {
    std::unique_lock lock(mu_);
    not_empty_.wait_for(lock, stop, timeout, [&] { return closed_ || count_ > 0; });
    return take_locked(lock);
  }

  std::optional<T> try_pop() {
    std::unique_lock lock(mu_);
    return take_locked(lock);
  }

  // End of stream: wakes every waiter; queued values stay available to consumers.
  void close() {
    {
      std::lock_guard lock(mu_);
      closed_ = true;
    }
    not_empty_.notify_all();
    not_full_.notify_all();
  }

  bool closed() const {
    std::lock_guard lock(mu_);
    return closed_;
  }
  // True once closed and drained: a consumer's loop condition.
  bool finished() const {
    std::lock_guard lock(mu_);
    return closed_ && count_ == 0;
  }
  size_t size() const {
    std::lock_guard lock(mu_);
    return count_;
  }
  size_t capacity() const { return capacity_; }
  Overflow policy() const { return policy_; }
  QueueCounters counters() const {
    std::lock_guard lock(mu_);
    return counters_;
  }

 private:
  void push_back_locked(T value) {
    const size_t i = (head_ + count_) % capacity_;
    if (i < slots_.size()) {
      slots_[i] = std::move(value);
    } else {
      slots_.push_back(std::move(value));  // first lap only: storage grows up to capacity once
    }
    ++count_;
  }
  void pop_front_locked() {
    head_ = (head_ + 1) % capacity_;
    --count_;
  }
  std::optional<T> take_locked(std::unique_lock<std::mutex>& lock) {
    if (count_ == 0) return std::nullopt;
    std::optional<T> v(std::move(slots_[head_]));
    pop_front_locked();
    ++counters_.popped;
    lock.unlock();
    not_full_.notify_one();
    return v;
  }

  mutable std::mutex mu_;
  std::condition_variable_any not_empty_;
  std::condition_variable_any not_full_;
  std::vector<T> slots_;
  size_t capacity_;
  Overflow policy_;
  size_t head_ = 0;
  size_t count_ = 0;
  bool closed_ = false;
  QueueCounters counters_;
};

}  // namespace ego4o::stream
