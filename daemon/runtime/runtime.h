// The capture daemon runtime: drivers -> rings -> pipeline thread -> inference thread -> publisher, with control and
// recording.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "daemon/daemon_config.h"
#include "daemon/runtime/control.h"
#include "daemon/runtime/estimators.h"
#include "daemon/runtime/ingest.h"
#include "daemon/runtime/latency.h"
#include "daemon/runtime/publisher.h"
#include "daemon/runtime/recorder.h"
#include "daemon/runtime/signals.h"
#include "drivers/driver.h"
#include "pipeline/stream/calibration.h"
#include "pipeline/stream/estimator.h"
#include "pipeline/stream/resampler.h"
#include "pipeline/stream/ring_buffer.h"
#include "pipeline/stream/seq_tracker.h"
#include "pipeline/stream/tokenizer.h"
#include "proto/ego4o.pb.h"

namespace zmq {
class context_t;
}

namespace ego4o::runtime {

struct RuntimeOptions {
  daemon::DaemonConfig config;
  EstimatorTable estimators = builtin_estimators();
  // Sources made by the caller (e.g. `ego4o replay`), started in addition to config.imu/camera.
  std::vector<std::unique_ptr<drivers::ImuSource>> extra_sources;
  // Stop by itself once every source has finished (a finite sim run, the end of a recording).
  bool stop_when_sources_finish = true;
  // Sample stamps are on this machine's steady clock now (live drivers, sim at speed 1), so
  // publish_t_ns - t_ns is a latency. False for replays (recorded stamps) and virtual clocks:
  // the sample->publish latency is then not recorded (Status.latency.count = 0). The runtime also
  // turns it off by itself when a source says its stamps are not live (ImuSource::live_stamps).
  bool live_clock = true;
};

// Why the daemon stopped, and how.
struct RunResult {
  int exit_code = 0;
  std::string reason;
};

// One daemon (docs/DAEMON.md has the thread and queue diagram):
//   driver threads -> IngestSink (per-sensor DropOldestRing) -> pipeline thread [merge by arrival /
//   host time, Resampler, Calibrator, Tokenizer; recording queue] -> inference queue (BoundedQueue) ->
//   inference thread [PoseEstimator] -> publisher queue -> publisher thread [XPUB socket];
//   control thread [ROUTER socket] -> command queue -> pipeline thread.
// The pipeline thread alone owns the streaming state (resampler, calibration, tokenizer, enabled
// mask, description, the recording), so control commands run there, between batches, in the
// same order relative to the samples as they are recorded: a replay re-applies them at the same place.
class Runtime final : private ControlHandler {
 public:
  // Builds everything that can fail before any thread runs: the estimator (and its warm-up), the
  // sources (config errors name file:line:key), the sockets (bind errors name the endpoint), the
  // recording of config.record.path. Throws std::runtime_error / core::ConfigError.
  explicit Runtime(RuntimeOptions opt);
  ~Runtime() override;
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  // Starts the threads, waits for publish.wait_for_subscribers, starts the sources, then blocks
  // until a stop: SIGINT/SIGTERM (through `signals`), the control `shutdown`, request_stop(),
  // `for_s` seconds, or every source finished. Then shuts down in order (shutdown()).
  RunResult run(std::optional<double> for_s = std::nullopt, SignalWaiter* signals = nullptr);

  void request_stop(const std::string& why);  // thread-safe, returns at once
  bool running() const { return running_.load(); }

  v1::Status status() override;  // thread-safe snapshot (close_period false)
  // The bound endpoints (a tcp port 0 in the config is resolved to the port the OS chose).
  std::string pub_endpoint() const;
  std::string control_endpoint() const;
  ControlCounters control_counters() const { return dispatcher_->counters(); }
  PublisherCounters publisher_counters() const { return publisher_->counters(); }
  IngestCounters ingest_counters() const { return sink_->counters(); }

 private:
  struct Command;
  struct SensorBoard {
    bool seen = false;
    uint32_t sensor_id = 0;
    std::string driver;
    bool present = false;
    bool calibrated = false;
    uint64_t samples = 0;
    stream::SeqCounts seq;  // this sensor's SeqTracker: gaps, reordered, duplicates, resets
    uint64_t late = 0;
    int64_t last_host_t_ns = 0;
  };
  // What the pipeline thread shows the status builder (copied under board_mu_ once per batch).
  struct Board {
    std::array<SensorBoard, core::kNumImuLocations> sensors{};
    core::ImuMask active = 0;
    core::ImuMask enabled = core::kAllImus;
    v1::CalibrationState calibration = v1::CALIBRATION_STATE_UNCALIBRATED;
    float calibration_progress = 0.0f;
    std::string description;
    int64_t data_t_ns = 0;  // newest sample host time
    uint64_t frames = 0, steps = 0, frames_skipped = 0, frames_on_silence = 0, frames_discarded = 0, late = 0;
    uint64_t driver_errors = 0, end_of_streams = 0;
    uint64_t future_samples = 0;        // live stamps too far ahead of the host clock: refused (runtime.cpp)
    uint64_t seq_resets = 0;            // sequence numbers that jumped by more than SeqTracker::kResetJump
    uint64_t seq_duplicates = 0;        // samples numbered like one already seen: refused
    uint64_t resampler_duplicates = 0;  // same stamp and number as a buffered sample (older than the seq window)
    uint64_t resampler_overflow = 0;    // dropped to keep stream.resampler's per-sensor buffer bound
    uint64_t recorded_bad_records = 0;  // replayed text records that could not be applied
  };

  // ControlHandler (control thread): each becomes a Command run by the pipeline thread.
  std::string calibrate() override;
  std::string start_recording(const std::string& path) override;
  std::string stop_recording() override;
  std::string set_description(const std::string& text) override;
  std::string set_active_sensors(uint32_t mask) override;
  std::string shutdown() override;
  std::string submit(std::shared_ptr<Command> c);

  // Pipeline thread.
  void pipeline_loop();
  void handle_batch(std::vector<IngestItem>& batch, bool last);
  void poll_frames();
  void process_frame(const stream::ResampledFrame& f);
  void run_commands();
  std::string apply(Command& c);
  void apply_recorded_text(const drivers::DriverEvent& e);
  void begin_calibration(const std::string& why);
  void apply_active_sensors(core::ImuMask m, bool record);
  void apply_description(const std::string& text, bool record);
  std::string open_recording(const std::string& path);
  void close_recording(const std::string& why);
  void record(replay::Record r);
  void event(v1::EventKind kind, int64_t t_ns, std::string message,
             std::optional<core::ImuLocation> loc = std::nullopt);
  void update_board();

  // Inference thread.
  void inference_loop();

  v1::Status build_status(bool close_period);
  void shutdown_in_order(const std::string& reason);

  RuntimeOptions opt_;
  const daemon::DaemonConfig& cfg_;
  bool lossless_;
  bool live_clock_ = false;  // opt_.live_clock and every IMU source's live_stamps(), set once the sources exist
  int64_t started_t_ns_;

  std::unique_ptr<zmq::context_t> ctx_;
  std::unique_ptr<stream::PoseEstimator> estimator_;
  std::unique_ptr<IngestSink> sink_;
  std::vector<std::unique_ptr<drivers::ImuSource>> imu_sources_;
  std::vector<std::unique_ptr<drivers::CameraSource>> camera_sources_;
  std::unique_ptr<Publisher> publisher_;
  std::unique_ptr<ControlDispatcher> dispatcher_;
  std::unique_ptr<ControlServer> control_;
  std::string pub_endpoint_, control_endpoint_;

  // Pipeline-thread state.
  stream::Resampler resampler_;
  stream::Calibrator calibrator_;
  stream::Tokenizer tokenizer_;
  std::vector<stream::ResampledFrame> frames_;
  ArrivalOrder arrival_;  // deterministic merge order
  core::ImuMask last_present_ = 0;
  uint32_t world_epoch_ = 0;  // calibrations so far (TokenStep::world_epoch)
  std::array<std::optional<uint32_t>, core::kNumImuLocations> swap_reported_{};  // last uncalibrated id announced
  std::array<stream::SeqTracker, core::kNumImuLocations> seq_{};
  Board work_;                          // the pipeline's own copy, published to board_
  int64_t data_advanced_wall_ns_ = 0;   // steady clock when work_.data_t_ns last moved (poll_frames)
  std::shared_ptr<Recorder> recorder_;  // swapped under recorder_mu_ (status reads it)
  stream::BoundedQueue<stream::TokenStep> inference_queue_;
  stream::BoundedQueue<std::shared_ptr<Command>> commands_;

  LatencyTracker model_latency_;

  mutable std::mutex board_mu_;
  Board board_;
  mutable std::mutex recorder_mu_;
  mutable std::mutex status_mu_;  // rates between status periods
  std::array<uint64_t, core::kNumImuLocations> rate_samples_{};
  std::array<float, core::kNumImuLocations> rate_hz_{};
  int64_t rate_t_ns_ = 0;

  std::atomic<bool> running_{false};
  std::atomic<bool> input_done_{false};
  std::atomic<bool> stopping_{false};
  std::atomic<bool> failed_{false};
  std::mutex stop_mu_;
  std::condition_variable stop_cv_;
  std::string stop_reason_;
  std::string recording_failure_;  // the first recording that hit an I/O error (the exit status is then 1)
  bool stop_requested_ = false;

  std::jthread pipeline_thread_;
  std::jthread inference_thread_;
};

}  // namespace ego4o::runtime
