// Helpers shared by the driver tests: a sink that keeps everything, per-sensor views, sample equality.
#pragma once

#include <algorithm>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include "drivers/driver.h"

namespace ego4o::test {

// Keeps every sample, frame and event (thread-safe, as SampleSink requires).
class CollectSink final : public drivers::SampleSink {
 public:
  void push_imu(const stream::ImuSample& s) override {
    std::lock_guard lock(m_);
    imu_.push_back(s);
  }
  void push_frame(const stream::CameraFrame& f) override {
    std::lock_guard lock(m_);
    frames_.push_back(f);
  }
  void push_event(const drivers::DriverEvent& e) override {
    std::lock_guard lock(m_);
    events_.push_back(e);
  }
  std::vector<stream::ImuSample> imu() const {
    std::lock_guard lock(m_);
    return imu_;
  }
  std::vector<stream::CameraFrame> frames() const {
    std::lock_guard lock(m_);
    return frames_;
  }
  std::vector<drivers::DriverEvent> events() const {
    std::lock_guard lock(m_);
    return events_;
  }
  size_t imu_count() const {
    std::lock_guard lock(m_);
    return imu_.size();
  }
  void clear_frames() {
    std::lock_guard lock(m_);
    frames_.clear();
  }

 private:
  mutable std::mutex m_;
  std::vector<stream::ImuSample> imu_;
  std::vector<stream::CameraFrame> frames_;
  std::vector<drivers::DriverEvent> events_;
};

inline std::vector<stream::ImuSample> of_location(const std::vector<stream::ImuSample>& all, core::ImuLocation l) {
  std::vector<stream::ImuSample> out;
  std::copy_if(all.begin(), all.end(), std::back_inserter(out), [&](const auto& s) { return s.location == l; });
  return out;
}

inline bool same_sample(const stream::ImuSample& a, const stream::ImuSample& b) {
  return a.location == b.location && a.sensor_id == b.sensor_id && a.device_t_ns == b.device_t_ns &&
         a.host_t_ns == b.host_t_ns && a.seq == b.seq && a.acc_mps2 == b.acc_mps2 &&
         a.acc_includes_gravity == b.acc_includes_gravity && a.flags == b.flags &&
         a.q_world_sensor.has_value() == b.q_world_sensor.has_value() &&
         (!a.q_world_sensor || a.q_world_sensor->coeffs() == b.q_world_sensor->coeffs()) &&
         a.gyro_radps == b.gyro_radps;
}

// Runs a source to its end (it must finish by itself: duration_s or the end of a recording).
template <typename Source>
void run_to_end(Source& src, drivers::SampleSink& sink) {
  src.start(sink);
  while (!src.finished()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  src.stop();
}

}  // namespace ego4o::test
