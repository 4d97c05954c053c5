// IngestSink: arrival order across rings, drop-oldest counting (live), waiting for room (lossless), release on
// shutdown.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <limits>
#include <set>
#include <thread>

#include "daemon/runtime/ingest.h"
#include "pipeline/stream/frame_pool.h"

using namespace ego4o;
using runtime::IngestItem;
using runtime::IngestSink;

namespace {

stream::ImuSample sample(core::ImuLocation loc, uint64_t seq, int64_t t_ns) {
  stream::ImuSample s;
  s.location = loc;
  s.seq = seq;
  s.host_t_ns = t_ns;
  return s;
}

}  // namespace

TEST_CASE("items keep their arrival order across rings", "[daemon][ingest]") {
  IngestSink sink(16, false);
  sink.push_imu(sample(core::ImuLocation::RW, 0, 300));
  sink.push_imu(sample(core::ImuLocation::H, 0, 100));
  drivers::DriverEvent e;
  e.type = drivers::DriverEventType::kRecordedText;
  e.host_t_ns = 150;
  sink.push_event(e);
  sink.push_imu(sample(core::ImuLocation::H, 1, 200));
  std::vector<IngestItem> out;
  CHECK(sink.drain(out) == 4);
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.order < b.order; });
  CHECK(out[0].host_t_ns == 300);
  CHECK(out[1].host_t_ns == 100);
  CHECK(std::holds_alternative<drivers::DriverEvent>(out[2].value));
  CHECK(out[3].host_t_ns == 200);
  out.clear();
  CHECK(sink.drain(out) == 0);
}

TEST_CASE("a full ring drops the oldest samples of that sensor only, counted", "[daemon][ingest]") {
  IngestSink sink(16, false);
  for (int i = 0; i < 40; ++i) sink.push_imu(sample(core::ImuLocation::LW, i, i));
  sink.push_imu(sample(core::ImuLocation::H, 0, 0));
  const auto c = sink.counters();
  CHECK(c.imu[core::index_of(core::ImuLocation::LW)].dropped == 24);
  CHECK(c.imu[core::index_of(core::ImuLocation::H)].dropped == 0);
  std::vector<IngestItem> out;
  sink.drain(out);
  REQUIRE(out.size() == 17);
  uint64_t oldest_lw = 1000;
  for (const auto& it : out) {
    const auto& s = std::get<stream::ImuSample>(it.value);
    if (s.location == core::ImuLocation::LW) oldest_lw = std::min(oldest_lw, s.seq);
  }
  CHECK(oldest_lw == 24);  // the newest 16 of LW survive
}

TEST_CASE("lossless: producers wait for room instead of dropping", "[daemon][ingest]") {
  IngestSink sink(16, true);
  const int n = 2000;
  std::thread producer([&] {
    for (int i = 0; i < n; ++i) sink.push_imu(sample(core::ImuLocation::RP, i, i));
  });
  std::vector<IngestItem> all;
  while (static_cast<int>(all.size()) < n) {
    sink.wait(std::chrono::milliseconds(5));
    sink.drain(all);
  }
  producer.join();
  const auto c = sink.counters();
  CHECK(c.imu[core::index_of(core::ImuLocation::RP)].dropped == 0);
  CHECK(c.waits > 0);
  for (int i = 0; i < n; ++i) CHECK(std::get<stream::ImuSample>(all[i].value).seq == static_cast<uint64_t>(i));
}

TEST_CASE("lossless: producers sharing one ring (events) never overfill it", "[daemon][ingest]") {
  // Four sources push driver events into the one shared events ring; the room check and the push are
  // one step, so nothing is dropped and the arrival numbers have no gap for ArrivalOrder to wait on.
  IngestSink sink(16, true, 64, /*event_capacity=*/8);
  const int per = 3000, producers = 4;
  std::vector<std::thread> threads;
  for (int p = 0; p < producers; ++p) {
    threads.emplace_back([&sink, p] {
      for (int i = 0; i < per; ++i) {
        drivers::DriverEvent e;
        e.host_t_ns = p * per + i;
        sink.push_event(e);
      }
    });
  }
  std::vector<IngestItem> all;
  // A drop would leave the count short forever: stop draining once the producers are done instead.
  std::atomic<int> done{0};
  std::thread joiner([&] {
    for (auto& t : threads) t.join();
    done = 1;
  });
  while (!done.load() || sink.drain(all) > 0) {
    sink.wait(std::chrono::milliseconds(1));
    sink.drain(all);
  }
  joiner.join();
  CHECK(sink.counters().events.dropped == 0);
  runtime::ArrivalOrder order;
  order.order(all, false);
  CHECK(all.size() == static_cast<size_t>(per * producers));
  CHECK(order.held() == 0);
}

TEST_CASE(
    "samples with non-finite or out-of-range values or stamps, a non-unit orientation or an unknown location "
    "are refused, counted",
    "[daemon][ingest]") {
  IngestSink sink(16, false);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto good = sample(core::ImuLocation::LW, 0, 10);
  good.q_world_sensor = core::Quat(Eigen::AngleAxisd(0.3, core::Vec3::UnitX()));
  good.gyro_radps = stream::Vec3(0.1, 0.2, 0.3);
  sink.push_imu(good);
  auto bad_acc = good;
  bad_acc.acc_mps2.y() = nan;
  auto bad_gyro = good;
  bad_gyro.gyro_radps->z() = std::numeric_limits<double>::infinity();
  auto zero_q = good;
  zero_q.q_world_sensor = core::Quat(0, 0, 0, 0);
  auto nan_q = good;
  nan_q.q_world_sensor = core::Quat(nan, 0, 0, 0);
  auto bad_loc = good;
  bad_loc.location = static_cast<core::ImuLocation>(7);
  // Finite, but no sensor measures them, and two of them interpolate to infinity.
  auto huge_acc = good;
  huge_acc.acc_mps2.x() = 1e308;
  auto huge_gyro = good;
  huge_gyro.gyro_radps->x() = -2e3;
  // A stamp the frame grid cannot reach (a replayed file's garbage field).
  auto far_stamp = good;
  far_stamp.host_t_ns = std::numeric_limits<int64_t>::max();
  for (const auto& s : {bad_acc, bad_gyro, zero_q, nan_q, bad_loc, huge_acc, huge_gyro, far_stamp}) sink.push_imu(s);
  // The largest values a 400 g accelerometer or a 4000 deg/s gyro reports pass.
  auto strong = good;
  strong.acc_mps2 = stream::Vec3(3924, -3924, 0);
  strong.gyro_radps = stream::Vec3(70, 0, -70);
  sink.push_imu(strong);
  sink.push_imu(good);
  std::vector<IngestItem> out;
  CHECK(sink.drain(out) == 3);
  CHECK(sink.counters().invalid == 8);
}

TEST_CASE("release() frees a lossless producer that nobody drains", "[daemon][ingest]") {
  IngestSink sink(16, true);
  std::atomic<bool> finished{false};
  std::thread producer([&] {
    for (int i = 0; i < 20; ++i) sink.push_imu(sample(core::ImuLocation::H, i, i));
    finished = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  CHECK_FALSE(finished.load());  // blocked on the full ring
  sink.release();
  producer.join();
  CHECK(finished.load());
  CHECK(sink.counters().imu[0].dropped == 4);  // after release, a full ring drops again
}

TEST_CASE("camera pixels are released at the sink", "[daemon][ingest]") {
  stream::BufferPool pool(64, 1);
  IngestSink sink(16, false);
  {
    stream::CameraFrame f;
    f.host_t_ns = 5;
    f.pixels = pool.acquire();
    REQUIRE(f.pixels);
    sink.push_frame(f);
  }
  CHECK(pool.available() == 1);  // back in the pool although the frame is still queued
  std::vector<IngestItem> out;
  sink.drain(out);
  REQUIRE(out.size() == 1);
  CHECK_FALSE(std::get<stream::CameraFrame>(out[0].value).pixels);
}

TEST_CASE("wait() returns early on a push or wake(), else after the timeout", "[daemon][ingest]") {
  IngestSink sink(16, false);
  auto t0 = std::chrono::steady_clock::now();
  sink.wait(std::chrono::milliseconds(50));
  CHECK(std::chrono::steady_clock::now() - t0 >= std::chrono::milliseconds(45));
  std::thread w([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    sink.wake();
  });
  t0 = std::chrono::steady_clock::now();
  sink.wait(std::chrono::seconds(5));
  CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(2));
  w.join();
}

TEST_CASE("ArrivalOrder releases only the consecutive run of arrival numbers", "[daemon][ingest]") {
  auto item = [](uint64_t order) {
    IngestItem it;
    it.order = order;
    return it;
  };
  auto orders = [](const std::vector<IngestItem>& b) {
    std::vector<uint64_t> o;
    for (const auto& x : b) o.push_back(x.order);
    return o;
  };
  runtime::ArrivalOrder ao;
  std::vector<IngestItem> b{item(3), item(0), item(4), item(1)};
  ao.order(b, false);
  CHECK(orders(b) == std::vector<uint64_t>{0, 1});
  CHECK(ao.held() == 2);
  b = {item(5), item(2)};
  ao.order(b, false);
  CHECK(orders(b) == std::vector<uint64_t>{2, 3, 4, 5});
  CHECK(ao.held() == 0);
  b = {item(8)};  // 6 and 7 not here yet
  ao.order(b, false);
  CHECK(b.empty());
  b = {item(9)};
  ao.order(b, true);  // the final batch releases everything held, in order
  CHECK(orders(b) == std::vector<uint64_t>{8, 9});
  CHECK(ao.next() == 10);
}

TEST_CASE("lossless ingest plus ArrivalOrder reproduces the push order across rings exactly", "[daemon][ingest]") {
  IngestSink sink(8, true);
  const int n = 20000;
  const core::ImuLocation locs[] = {core::ImuLocation::H, core::ImuLocation::LW, core::ImuLocation::RP};
  std::thread producer([&] {
    for (int i = 0; i < n; ++i) sink.push_imu(sample(locs[(i * 7 / 3) % 3], i, 0));
  });
  runtime::ArrivalOrder ao;
  std::vector<uint64_t> seen;
  std::vector<IngestItem> batch;
  while (static_cast<int>(seen.size()) < n) {
    sink.wait(std::chrono::milliseconds(1));
    batch.clear();
    sink.drain(batch);
    ao.order(batch, false);
    for (const auto& it : batch) seen.push_back(std::get<stream::ImuSample>(it.value).seq);
  }
  producer.join();
  bool in_order = true;
  for (int i = 0; i < n; ++i) in_order = in_order && seen[i] == static_cast<uint64_t>(i);
  CHECK(in_order);
}
