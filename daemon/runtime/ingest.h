// The daemon's SampleSink: per-sensor drop-oldest rings that driver threads push into and the pipeline drains.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <variant>
#include <vector>

#include "drivers/driver.h"
#include "pipeline/core/imu_location.h"
#include "pipeline/stream/ring_buffer.h"

namespace ego4o::runtime {

// One thing a source pushed, stamped with its arrival order at the sink (one counter for all
// sources), so the pipeline can put a drained batch back in arrival order (see IngestSink).
struct IngestItem {
  uint64_t order = 0;
  int64_t host_t_ns = 0;
  std::variant<stream::ImuSample, stream::CameraFrame, drivers::DriverEvent> value;
};

struct IngestCounters {
  std::array<stream::QueueCounters, core::kNumImuLocations> imu{};  // per location ring
  stream::QueueCounters camera;
  stream::QueueCounters events;
  uint64_t waits = 0;    // lossless pushes that had to wait for room
  uint64_t invalid = 0;  // IMU samples refused at the sink (see IngestSink::push_imu)
};

// Thread-safe sink for every source (driver threads push, the pipeline thread drains).
//  - One DropOldestRing per IMU location (capacity stream.ring_capacity), one for camera frames and
//    one for driver events: a stalled pipeline costs bounded memory and loses the OLDEST data,
//    counted per ring (Status.sensors[].ring_drops).
//  - Camera pixels are released at the sink (the pipeline uses only the metadata so far), so a
//    camera's fixed BufferPool is never held by queued frames.
//  - lossless (stream.deterministic): a push into a full ring waits for the pipeline to drain it
//    instead of dropping, which only a replay or a virtual-clock source can afford; release()
//    ends every wait (shutdown), after which full rings drop again. The room check and the push
//    happen under one lock, so two producers sharing a ring (the events ring) cannot overfill it.
//  - An IMU sample with a non-finite acceleration, gyro or orientation, an acceleration above 1e4 m/s²
//    or a rotation rate above 1e3 rad/s on any axis, a stamp outside the resampler's range (±2^62 ns),
//    a quaternion far from unit length, or a location outside the five is refused and counted (Status
//    error `invalid_sample`): one NaN would pass every calibration check (comparisons with NaN are
//    false) and poison every pose after it, and two finite values near DBL_MAX interpolate to inf.
class IngestSink final : public drivers::SampleSink {
 public:
  IngestSink(size_t ring_capacity, bool lossless, size_t camera_capacity = 64, size_t event_capacity = 1024);

  void push_imu(const stream::ImuSample& s) override;
  void push_frame(const stream::CameraFrame& f) override;
  void push_event(const drivers::DriverEvent& e) override;

  // Pipeline side. wait() returns when something was pushed (or wake() was called) since the last
  // wait, or after `timeout`. drain() appends everything queued, unsorted (ring by ring).
  void wait(std::chrono::milliseconds timeout);
  size_t drain(std::vector<IngestItem>& out);
  void wake();
  void release();

  IngestCounters counters() const;
  bool lossless() const { return lossless_; }

 private:
  template <typename Ring>
  void push_into(Ring& ring, IngestItem item);
  void signal();

  bool lossless_;
  std::array<std::unique_ptr<stream::DropOldestRing<IngestItem>>, core::kNumImuLocations> imu_;
  stream::DropOldestRing<IngestItem> camera_;
  stream::DropOldestRing<IngestItem> events_;
  std::atomic<uint64_t> order_{0};
  std::atomic<uint64_t> waits_{0};
  std::atomic<uint64_t> invalid_{0};

  std::mutex mu_;  // guards the two flags below; the condition variables use it
  std::condition_variable data_cv_;
  std::condition_variable room_cv_;
  bool signalled_ = false;
  bool released_ = false;
};

// Puts drained batches back into exact arrival order (the deterministic merge). The rings are
// drained one after the other while producers go on, so a batch may hold item n + 1 (from a ring
// drained later) without item n (pushed meanwhile into a ring drained earlier). order() sorts the
// batch by arrival number and keeps only the run of consecutive numbers that continues the last
// batch; the rest is held for the next call. Lossless rings never drop, so every number arrives;
// with `last` (the final batch, after the producers stopped) everything held is released.
class ArrivalOrder {
 public:
  void order(std::vector<IngestItem>& batch, bool last);
  size_t held() const { return held_.size(); }
  uint64_t next() const { return next_; }

 private:
  std::vector<IngestItem> held_;
  uint64_t next_ = 0;
};

}  // namespace ego4o::runtime
