// LatencyTracker and summarize_latency: nearest-rank percentiles per status period.
#include <catch2/catch.hpp>

#include <thread>
#include <vector>

#include "daemon/runtime/latency.h"

using namespace ego4o::runtime;

TEST_CASE("nearest-rank percentiles of 1..100 ms", "[daemon][latency]") {
  std::vector<int64_t> v;
  for (int i = 100; i >= 1; --i) v.push_back(int64_t{i} * 1'000'000);  // unsorted on purpose
  const auto s = summarize_latency(v, v.size());
  CHECK(s.p50_ms == Approx(50.0f));
  CHECK(s.p90_ms == Approx(90.0f));
  CHECK(s.p99_ms == Approx(99.0f));
  CHECK(s.max_ms == Approx(100.0f));
  CHECK(s.count == 100);
}

TEST_CASE("percentiles of small and empty sets", "[daemon][latency]") {
  const auto e = summarize_latency({}, 0);
  CHECK(e.count == 0);
  CHECK(e.p50_ms == 0.0f);
  CHECK(e.max_ms == 0.0f);
  const auto one = summarize_latency({7'000'000}, 1);
  CHECK(one.p50_ms == Approx(7.0f));
  CHECK(one.p99_ms == Approx(7.0f));
  // Two values: p50 is the lower (rank ceil(0.5 * 2) = 1), p90 and p99 the upper.
  const auto two = summarize_latency({4'000'000, 2'000'000}, 2);
  CHECK(two.p50_ms == Approx(2.0f));
  CHECK(two.p90_ms == Approx(4.0f));
  // One outlier in 100 shows at p99 only when it is the 100th value.
  std::vector<int64_t> v(99, 1'000'000);
  v.push_back(500'000'000);
  const auto o = summarize_latency(v, v.size());
  CHECK(o.p99_ms == Approx(1.0f));
  CHECK(o.max_ms == Approx(500.0f));
}

TEST_CASE("a tracker rolls periods and keeps the last one", "[daemon][latency]") {
  LatencyTracker t;
  CHECK(t.last().count == 0);
  for (int i = 1; i <= 10; ++i) t.record_ns(int64_t{i} * 1'000'000);
  CHECK(t.current().count == 10);
  CHECK(t.current().max_ms == Approx(10.0f));
  const auto first = t.roll();
  CHECK(first.count == 10);
  CHECK(first.p50_ms == Approx(5.0f));
  CHECK(t.current().count == 0);  // a new period
  CHECK(t.last().p50_ms == Approx(5.0f));
  t.record_ns(3'000'000);
  const auto second = t.roll();
  CHECK(second.count == 1);
  CHECK(second.max_ms == Approx(3.0f));
  CHECK(t.last().count == 1);
}

TEST_CASE("a tracker bounds its memory but counts everything", "[daemon][latency]") {
  LatencyTracker t(8);
  for (int i = 0; i < 100; ++i) t.record_ns(i < 8 ? 1'000'000 : 900'000'000);
  const auto s = t.roll();
  CHECK(s.count == 100);
  CHECK(s.max_ms == Approx(1.0f));  // only the first 8 values are kept
}

TEST_CASE("a tracker is safe to record from several threads", "[daemon][latency]") {
  LatencyTracker t;
  std::vector<std::thread> th;
  for (int k = 0; k < 4; ++k) {
    th.emplace_back([&] {
      for (int i = 0; i < 1000; ++i) t.record_ns(1'000'000);
    });
  }
  for (int i = 0; i < 20; ++i) (void)t.current();
  for (auto& x : th) x.join();
  CHECK(t.roll().count == 4000);
}
