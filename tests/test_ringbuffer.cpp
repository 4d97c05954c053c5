// Ring buffers and queues: wrap-around, drop-oldest counts, SPSC/MPSC across threads, end of stream, buffer pool.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "pipeline/stream/frame_pool.h"
#include "pipeline/stream/ring_buffer.h"
#include "pipeline/stream/sample.h"

using namespace ego4o::stream;
using namespace std::chrono_literals;

TEST_CASE("drop-oldest ring wraps around and keeps order", "[ring]") {
  DropOldestRing<int> r(4);
  CHECK(r.capacity() == 4);
  CHECK_FALSE(r.pop());
  for (int i = 1; i <= 3; ++i) CHECK_FALSE(r.push(i));
  CHECK(r.pop() == 1);
  CHECK_FALSE(r.push(4));
  CHECK_FALSE(r.push(5));  // now full: 2 3 4 5, the write index has wrapped
  CHECK(r.size() == 4);
  CHECK(r.push(6));  // drops 2
  std::vector<int> out;
  CHECK(r.drain(out) == 4);
  CHECK(out == std::vector<int>{3, 4, 5, 6});
  CHECK(r.empty());
  const auto c = r.counters();
  CHECK(c.pushed == 6);
  CHECK(c.popped == 5);
  CHECK(c.dropped == 1);
  // Many laps keep FIFO order.
  for (int lap = 0; lap < 10; ++lap) {
    for (int i = 0; i < 3; ++i) r.push(lap * 10 + i);
    for (int i = 0; i < 3; ++i) CHECK(r.pop() == lap * 10 + i);
  }
  // drain with a limit takes the oldest first.
  for (int i = 0; i < 4; ++i) r.push(i);
  out.clear();
  CHECK(r.drain(out, 2) == 2);
  CHECK(out == std::vector<int>{0, 1});
  CHECK(r.size() == 2);
}

TEST_CASE("drop-oldest ring overflow keeps the newest and counts every drop", "[ring]") {
  DropOldestRing<ImuSample> r(8);
  int dropped_returns = 0;
  for (uint64_t i = 0; i < 100; ++i) {
    ImuSample s;
    s.seq = i;
    s.host_t_ns = static_cast<int64_t>(i) * 10'000'000;
    s.q_world_sensor = Quat::Identity();
    if (r.push(s)) ++dropped_returns;
  }
  CHECK(dropped_returns == 92);
  CHECK(r.counters().dropped == 92);
  std::vector<ImuSample> out;
  r.drain(out);
  REQUIRE(out.size() == 8);
  for (size_t i = 0; i < out.size(); ++i) CHECK(out[i].seq == 92 + i);
  CHECK(out.back().q_world_sensor.has_value());
  CHECK_THROWS_AS(DropOldestRing<int>(0), std::invalid_argument);
}

TEST_CASE("drop-oldest ring across a producer and a consumer thread", "[ring][threads]") {
  constexpr uint64_t kN = 200'000;
  DropOldestRing<uint64_t> r(64);
  std::atomic<bool> done{false};
  std::thread producer([&] {
    for (uint64_t i = 0; i < kN; ++i) {
      r.push(i);
      if (i % 1000 == 0) std::this_thread::yield();
    }
    done = true;
  });
  std::vector<uint64_t> got;
  std::vector<uint64_t> batch;
  int64_t last = -1;
  bool ordered = true;
  while (!done || !r.empty()) {
    batch.clear();
    r.drain(batch);
    for (uint64_t v : batch) {
      if (static_cast<int64_t>(v) <= last) ordered = false;
      last = static_cast<int64_t>(v);
    }
    got.insert(got.end(), batch.begin(), batch.end());
    if (got.size() % 7 == 0) std::this_thread::sleep_for(10us);  // a slow consumer forces drops
  }
  producer.join();
  const auto c = r.counters();
  CHECK(ordered);
  CHECK(c.pushed == kN);
  CHECK(c.popped == got.size());
  CHECK(c.popped + c.dropped == kN);
  REQUIRE_FALSE(got.empty());
  CHECK(got.back() == kN - 1);  // the newest value always survives
}

TEST_CASE("bounded blocking queue: several producers, end of stream, nothing lost", "[queue][threads]") {
  constexpr int kProducers = 3, kEach = 20'000;
  BoundedQueue<std::pair<int, int>> q(16, Overflow::kBlock);
  std::vector<std::thread> producers;
  std::atomic<int> refused{0};  // Catch2 assertions are not thread-safe: count, check on the main thread
  for (int p = 0; p < kProducers; ++p) {
    producers.emplace_back([&, p] {
      for (int i = 0; i < kEach; ++i) {
        if (!q.push({p, i})) ++refused;
      }
    });
  }
  std::thread closer([&] {
    for (auto& t : producers) t.join();
    q.close();
  });
  std::vector<int> next(kProducers, 0);
  int total = 0;
  bool ordered = true;
  while (auto v = q.pop()) {
    if (v->second != next[v->first]) ordered = false;
    next[v->first] = v->second + 1;
    ++total;
  }
  closer.join();
  CHECK(refused == 0);
  CHECK(ordered);
  CHECK(total == kProducers * kEach);
  CHECK(q.finished());
  CHECK(q.counters().dropped == 0);
  CHECK_FALSE(q.push({0, 0}));  // after close
}

TEST_CASE("bounded queue overflow policies and timeouts", "[queue]") {
  BoundedQueue<int> oldest(3, Overflow::kDropOldest);
  for (int i = 0; i < 5; ++i) CHECK(oldest.push(i));
  CHECK(oldest.counters().dropped == 2);
  CHECK(oldest.pop() == 2);
  CHECK(oldest.pop() == 3);
  CHECK(oldest.pop() == 4);
  CHECK_FALSE(oldest.try_pop());

  BoundedQueue<int> newest(3, Overflow::kDropNewest);
  for (int i = 0; i < 5; ++i) CHECK(newest.push(i) == (i < 3));
  CHECK(newest.counters().dropped == 2);
  CHECK(newest.pop() == 0);

  BoundedQueue<int> block(2, Overflow::kBlock);
  CHECK(block.try_push(1));
  CHECK(block.try_push(2));
  CHECK_FALSE(block.try_push(3));  // full: try_push never waits
  CHECK(block.pop_for(1ms) == 1);
  CHECK(block.pop_for(1ms) == 2);
  const auto t0 = std::chrono::steady_clock::now();
  CHECK_FALSE(block.pop_for(20ms));  // empty, not closed: times out
  CHECK(std::chrono::steady_clock::now() - t0 >= 15ms);
  CHECK_FALSE(block.closed());

  // Values queued before close() are still delivered, then end of stream.
  block.push(7);
  block.close();
  CHECK(block.pop() == 7);
  CHECK_FALSE(block.pop());
}

TEST_CASE("blocked producers and consumers wake on close and on stop", "[queue][threads]") {
  BoundedQueue<int> q(1, Overflow::kBlock);
  q.push(1);
  std::atomic<int> result{-1};
  std::thread blocked([&] { result = q.push(2) ? 1 : 0; });  // waits: full
  std::this_thread::sleep_for(20ms);
  CHECK(result == -1);
  q.close();
  blocked.join();
  CHECK(result == 0);

  BoundedQueue<int> empty(4, Overflow::kBlock);
  std::atomic<bool> returned{false};
  std::jthread consumer([&](std::stop_token st) {
    auto v = empty.pop(st);
    returned = !v.has_value();
  });
  std::this_thread::sleep_for(20ms);
  CHECK_FALSE(returned);
  consumer.request_stop();
  consumer.join();
  CHECK(returned);
}

TEST_CASE("buffer pool hands out a bounded set of buffers and takes them back", "[pool]") {
  BufferPool pool(640 * 480, 2);
  CHECK(pool.available() == 2);
  {
    CameraFrame a, b;
    a.pixels = pool.acquire();
    b.pixels = pool.acquire();
    REQUIRE(a.pixels);
    REQUIRE(b.pixels);
    CHECK(a.pixels.size() == 640 * 480);
    a.pixels.bytes()[0] = 42;
    CameraFrame copy = a;  // shares the pixels
    CHECK(copy.pixels.bytes()[0] == 42);
    CHECK(a.pixels.use_count() == 2);
    CHECK_FALSE(pool.acquire());  // exhausted: the caller drops the frame
    CHECK(pool.exhausted() == 1);
    CHECK(pool.available() == 0);
  }
  CHECK(pool.available() == 2);
  PooledBuffer outlives;
  {
    BufferPool temp(16, 1);
    outlives = temp.acquire();
  }
  CHECK(outlives.size() == 16);  // still valid after its pool is gone; freed when dropped
}
