// Resampling every sensor onto one frame grid (k / rate on the host clock) with a latency bound and staleness.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "pipeline/core/imu_location.h"
#include "pipeline/stream/sample.h"

namespace ego4o::stream {

struct ResamplerConfig {
  int frame_rate_hz = 30;                // the model rate (conventions.md); an integer so frame times are exact
  double max_latency_s = 0.1;            // a frame is emitted at the latest this long after its time
  double stale_after_s = 0.5;            // a sensor with no sample for longer is absent (configs/default.yaml)
  int64_t grid_origin_ns = 0;            // frame k is at grid_origin_ns + k / frame_rate_hz (host clock)
  int max_backlog_frames = 90;           // when the caller falls further behind, older frames are skipped
  size_t max_samples_per_sensor = 4096;  // bound on buffered samples (a sensor far in the future)

  void validate() const;  // throws std::invalid_argument naming the field
};

// One sensor's value at one frame time, still in device terms (uncalibrated: see calibration.h).
struct SensorFrame {
  bool present = false;
  bool interpolated = false;  // false: the previous sample held (the next one had not come in time)
  uint32_t sensor_id = 0;
  Vec3 acc_mps2 = Vec3::Zero();
  bool acc_includes_gravity = true;    // as in ImuSample
  std::optional<Quat> q_world_sensor;  // device world
  std::optional<Vec3> gyro_radps;
  int64_t newest_t_ns = 0;  // host time of the newest sample used for this value
};

struct ResampledFrame {
  int64_t index = 0;  // k: frames are at grid_origin_ns + k / rate; consecutive unless skipped
  int64_t t_ns = 0;
  std::array<SensorFrame, core::kNumImuLocations> sensors{};

  core::ImuMask present_mask() const;
  int64_t newest_sample_t_ns() const;  // over present sensors; 0 when none
};

struct SensorResampleStats {
  uint64_t samples = 0;     // accepted
  uint64_t late = 0;        // older than a frame already emitted (kept only as history)
  uint64_t duplicates = 0;  // same host time and seq as a buffered sample: dropped
  uint64_t overflow = 0;    // dropped to keep max_samples_per_sensor
  uint64_t invalid = 0;     // stamped outside time_in_range(): dropped
  uint64_t present_frames = 0;
  uint64_t held_frames = 0;    // present, but the value was held rather than interpolated
  uint64_t absent_frames = 0;  // emitted frames where the sensor was absent or stale
  int64_t last_host_t_ns = 0;  // newest sample seen
};

struct ResamplerStats {
  uint64_t frames = 0;
  uint64_t frames_on_deadline = 0;  // emitted because the data clock passed t_k + max_latency_s
  uint64_t frames_on_silence = 0;   // emitted by poll()'s wall-clock fallback
  uint64_t frames_skipped = 0;      // backlog beyond max_backlog_frames
  std::array<SensorResampleStats, core::kNumImuLocations> sensors{};
};

// Turns irregular per-sensor samples (any rate, jitter, dropouts, reordering) into frames at
// exact grid times. Single-threaded: the pipeline thread drains the rings into add() and calls
// poll(). Per sensor and frame time t_k, with a = the newest sample at or before t_k and b = the
// oldest after it, among samples with host times up to t_k + max_latency_s:
//  - no a, or t_k - a.t > stale_after_s: absent (a gap longer than stale_after_s marks the
//    sensor absent for the frames it covers beyond stale_after_s; a sensor not seen yet is absent);
//  - b and b.t - a.t <= stale_after_s: interpolated, acceleration and gyro linearly,
//    orientation by slerp (the shorter arc);
//  - otherwise a is held (zero-order hold), present.
//
// When a frame is emitted. The clock is the data's: T = the newest host time added so far. Frame
// k is emitted once every sensor is decided at t_k (it has a sample at or after t_k, or is stale
// there) or once T >= t_k + max_latency_s, whichever comes first, and before the next sample is
// inserted. So the frames are a function of the order of add() calls only: batching, or how late
// poll() runs, changes nothing, and a replay that adds the recorded samples in their recorded order
// reproduces the live frames. Samples must not be stamped in the future (core::DeviceClockMapper
// guarantees host_t_ns <= arrival; the daemon refuses live stamps over 1 s ahead). The wall clock is a fallback for
// silence only: poll(now) also emits frame k once now >= t_k + max_latency_s + stale_after_s, so frames (absent ones)
// keep coming when every sensor has stopped. Frames start at the first grid time at or after the
// first sample and follow without gaps, unless the stream jumps ahead by more than
// max_backlog_frames (then the older frames are skipped, counted).
class Resampler {
 public:
  explicit Resampler(ResamplerConfig cfg = {});

  // Samples stamped outside ±2^62 ns (146 years) are dropped and counted (SensorResampleStats::invalid):
  // the grid arithmetic needs the headroom, and no clock this runs on is near it.
  static constexpr int64_t kMaxAbsTimeNs = int64_t{1} << 62;
  static bool time_in_range(int64_t t_ns) { return t_ns >= -kMaxAbsTimeNs && t_ns <= kMaxAbsTimeNs; }

  void add(const ImuSample& s);

  // Appends every frame decided so far (and those the silence fallback releases at `now_ns`, host
  // clock) to `out`; returns how many.
  size_t poll(int64_t now_ns, std::vector<ResampledFrame>& out);

  // End of stream: emits every frame up to the newest sample, as if their deadlines had passed
  // (at most max_backlog_frames of them: older ones are skipped and counted, as on a jump ahead).
  size_t flush(std::vector<ResampledFrame>& out);

  void reset();  // forget all samples and the frame position (stats kept)

  int64_t frame_time_ns(int64_t k) const;
  int64_t frame_index_at_or_after(int64_t t_ns) const;
  std::optional<int64_t> next_frame_index() const { return next_k_; }
  const ResamplerStats& stats() const { return stats_; }
  const ResamplerConfig& config() const { return cfg_; }

 private:
  bool decided(int loc, int64_t t_ns) const;
  SensorFrame value_at(int loc, int64_t t_ns) const;
  enum class Why { kData, kDeadline, kSilence, kFlush };
  void emit(int64_t k, Why why);
  void skip_backlog(int64_t due_k);
  void advance();  // emits what the data decides

  ResamplerConfig cfg_;
  int64_t max_latency_ns_;
  int64_t stale_ns_;
  std::array<std::deque<ImuSample>, core::kNumImuLocations> buf_;  // sorted by host_t_ns
  std::optional<int64_t> next_k_;
  std::optional<int64_t> newest_t_ns_;
  std::optional<int64_t> last_emitted_t_ns_;
  std::vector<ResampledFrame> ready_;  // emitted, not yet handed out by poll()
  ResamplerStats stats_;
};

}  // namespace ego4o::stream
