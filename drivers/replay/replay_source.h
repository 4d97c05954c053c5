// The `replay` driver: plays a recording (recording.h) back through the SampleSink, like any live source.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "drivers/driver.h"
#include "drivers/replay/recording.h"
#include "pipeline/core/imu_location.h"

namespace ego4o::drivers {

// Options of the `replay` driver (docs/DRIVERS.md "replay").
struct ReplayConfig {
  std::string path;                          // the recording (relative paths: to the working directory)
  double speed = 1.0;                        // 1 real time, 4 four times faster, 0 as fast as possible
  bool loop = false;                         // start again at the end (each pass shifted in time, see below)
  bool skip_corrupt_chunks = false;          // salvage past a damaged chunk (ReaderOptions) instead of stopping there
  bool imu = true;                           // re-emit IMU samples
  bool camera = true;                        // re-emit camera frame metadata (recordings hold no pixels)
  bool text = true;                          // re-emit text records (config, descriptions, events) as kRecordedText
  bool mark_synthetic = true;                // add stream::kImuSynthetic to replayed IMU samples (sample.h)
  core::ImuMask locations = core::kAllImus;  // only these sensors (e.g. replay with a wrist removed)

  void validate() const;  // throws std::invalid_argument naming the field
};

// Throws core::ConfigError naming file:line:key (unknown keys, a missing `path`).
ReplayConfig load_replay_config(const DriverOptions& opt);

// Re-emits every record with its original timestamps and sequence numbers, in file order, paced
// on the recording's host_t_ns at `speed`. A truncated or damaged recording replays up to its last
// verified chunk (RecordingReader does that); what was discarded is in report(), logged, and sent
// as a kError event before kEndOfStream. With `loop`, pass n adds n x (span + one mean sample
// interval) to every timestamp and n x (max seq + 1) to every sequence number, so time and
// sequences keep increasing for the pipeline. An isolated stamp far off the recording's time line is skipped
// and counted (docs/DRIVERS.md "replay").
class ReplaySource final : public ImuSource {
 public:
  // Opens the file at once, so a missing or foreign file fails here (replay::RecordingError).
  explicit ReplaySource(ReplayConfig cfg, Clock* clock = nullptr);
  ~ReplaySource() override;

  std::string name() const override { return "replay"; }
  void start(SampleSink& sink) override;
  void stop() override;
  bool finished() const override { return finished_.load(std::memory_order_acquire); }
  DriverStats stats() const override { return stats_.snapshot(); }
  bool live_stamps() const override { return false; }  // the recorded stamps

  // The reader's report of the last finished pass (all zero before one ends).
  replay::ReadReport report() const;
  uint64_t passes() const { return passes_.load(std::memory_order_acquire); }

 private:
  void run(std::stop_token stop, SampleSink& sink);
  struct PassCounts {
    uint64_t in_file = 0;    // IMU samples and camera frames read
    uint64_t delivered = 0;  // of those, pushed to the sink (the imu, camera and locations options pass them)
  };
  // One pass over the file; false when stopped.
  bool play_pass(std::stop_token stop, SampleSink& sink, Pacer& pacer, replay::RecordingReader& reader,
                 PassCounts& counts);

  ReplayConfig cfg_;
  std::unique_ptr<replay::RecordingReader> first_reader_;  // opened by the constructor, used by pass 0
  std::unique_ptr<Clock> owned_clock_;
  Clock* clock_ = nullptr;
  AtomicDriverStats stats_;
  std::atomic<bool> finished_{false};
  std::atomic<uint64_t> passes_{0};
  mutable std::mutex report_mutex_;
  replay::ReadReport report_;
  // Per-pass time and sequence shifts (loop), and what the current pass has seen to compute them.
  int64_t t_shift_ns_ = 0;
  uint64_t seq_shift_ = 0;
  int64_t last_t_ns_ = 0;        // stamp of the last record emitted, for the closing events
  uint64_t stamp_outliers_ = 0;  // samples and frames skipped as stamp outliers, all passes (play_pass)
  bool started_ = false;
  std::jthread thread_;
};

// The registry's factory. Throws core::ConfigError (bad options, or a file that cannot be opened
// as a recording: the error names the `path` key and the reason).
std::unique_ptr<ImuSource> make_replay_source(const DriverOptions& opt);

}  // namespace ego4o::drivers
