// Clock helpers: device tick unwrapping with rollover and the host clock mapping.
#include <catch2/catch.hpp>

#include "pipeline/core/clock.h"

using namespace ego4o::core;

TEST_CASE("steady clock nanoseconds are monotonic", "[clock]") {
  const int64_t a = now_ns(), b = now_ns();
  CHECK(b >= a);
  CHECK(s_to_ns(1.5) == 1'500'000'000);
  CHECK(ns_to_s(250'000'000) == Approx(0.25));
}

TEST_CASE("16-bit tick counter unwraps across rollovers", "[clock]") {
  TickUnwrapper u(16, 1000.0);  // 1 kHz ticks, wraps every 65.536 s
  CHECK(u.unwrap(65000).t_ns == 0);
  CHECK(u.unwrap(65500).t_ns == 500'000'000);
  auto r = u.unwrap(100);  // wrapped: 65536 - 65000 + 100 = 636 ticks
  CHECK_FALSE(r.out_of_order);
  CHECK(r.t_ns == 636'000'000);
  CHECK(u.rollovers() == 1);
  // A sample from before the rollover that arrives late is flagged, with its true time.
  auto late = u.unwrap(65530);
  CHECK(late.out_of_order);
  CHECK(late.t_ns == 530'000'000);
  // A small backwards step without rollover is reordering, not a wrap.
  auto back = u.unwrap(90);
  CHECK(back.out_of_order);
  CHECK(u.rollovers() == 1);
  CHECK(u.unwrap(200).t_ns == 736'000'000);
  // Many rollovers accumulate.
  TickUnwrapper w(8, 100.0);
  int64_t last = -1;
  for (int i = 0; i < 1000; ++i) {
    auto x = w.unwrap(static_cast<uint64_t>(i * 7) & 0xff);
    CHECK(x.t_ns == i * 70'000'000LL);
    CHECK(x.t_ns > last);
    last = x.t_ns;
  }
  CHECK_THROWS(TickUnwrapper(1, 10));
  CHECK_THROWS(TickUnwrapper(16, 0));
}

TEST_CASE("device clock mapping follows the minimum delay", "[clock]") {
  DeviceClockMapper m(10 * kNsPerSecond);
  // Device time 0 arrives with 5 ms delay, then 1 ms: the smaller offset wins.
  CHECK(m.to_host_ns(0, 1'005'000'000) == 1'005'000'000);
  CHECK(m.to_host_ns(10'000'000, 1'011'000'000) == 1'011'000'000);
  CHECK(m.to_host_ns(20'000'000, 1'030'000'000) == 1'021'000'000);
}
