// The driver interfaces: sample sources (IMU, camera), the sink they push into, their stats and clocks.
#pragma once

#include <yaml-cpp/yaml.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "pipeline/core/config.h"
#include "pipeline/core/imu_location.h"
#include "pipeline/stream/sample.h"

namespace ego4o::drivers {

// ---------------------------------------------------------------------------------------------
// Events: what a driver says besides samples (docs/DRIVERS.md "Events"). Ids are never reused.
enum class DriverEventType : uint32_t {
  kConnected = 1,     // a sensor (location/sensor_id) or camera started delivering
  kDisconnected = 2,  // a sensor or camera vanished; samples may resume later (then kConnected again)
  kEndOfStream = 3,   // the source has nothing more to send (duration reached, end of a recording)
  kError = 4,         // something the operator should see (text says what); the source may go on
  kRecordedText = 5,  // a replayed text record: record_type = replay::RecordType value, kind, text
};

struct DriverEvent {
  DriverEventType type = DriverEventType::kConnected;
  std::string source;                         // ImuSource::name() / CameraSource::name()
  std::optional<core::ImuLocation> location;  // the IMU concerned, when the event is about one
  std::optional<uint32_t> camera_id;          // the camera concerned, when the event is about one
  uint32_t sensor_id = 0;
  int64_t host_t_ns = 0;     // on the source's clock (Clock::now_ns), like its samples
  uint16_t record_type = 0;  // kRecordedText only
  std::string kind;          // kRecordedText: the record's kind; else a short stable tag or empty
  std::string text;          // human-readable detail
};

// Where a source pushes. Implemented by the daemon (per-sensor rings, drop-oldest, counted) and
// by tests (collect everything). Every method is called from the source's reader thread(s), so an
// implementation must be thread-safe and must not block for long: a live device cannot wait.
// A source may push both IMU samples and camera frames (a replay does); its registry kind only
// says under which config list it is declared.
class SampleSink {
 public:
  virtual ~SampleSink() = default;
  virtual void push_imu(const stream::ImuSample& s) = 0;
  virtual void push_frame(const stream::CameraFrame& f) = 0;  // copies share the pooled pixels
  virtual void push_event(const DriverEvent& e) = 0;
};

// ---------------------------------------------------------------------------------------------
// Counters every source keeps (STYLE.md: losses are counted, never silent).
struct DriverStats {
  uint64_t samples = 0;       // IMU samples or camera frames pushed to the sink
  uint64_t drops = 0;         // samples lost before the sink (device gaps seen as seq gaps, pool exhausted, dropouts)
  uint64_t parse_errors = 0;  // undecodable packets / records (typed parser errors, counted)
  uint64_t reconnects = 0;    // a sensor or camera came back after a disconnect
  uint64_t disconnects = 0;   // a sensor or camera went away
};

// The same counters as atomics, for a source to bump from its reader thread and snapshot from any.
struct AtomicDriverStats {
  std::atomic<uint64_t> samples{0};
  std::atomic<uint64_t> drops{0};
  std::atomic<uint64_t> parse_errors{0};
  std::atomic<uint64_t> reconnects{0};
  std::atomic<uint64_t> disconnects{0};

  DriverStats snapshot() const {
    return {samples.load(std::memory_order_relaxed), drops.load(std::memory_order_relaxed),
            parse_errors.load(std::memory_order_relaxed), reconnects.load(std::memory_order_relaxed),
            disconnects.load(std::memory_order_relaxed)};
  }
};

// ---------------------------------------------------------------------------------------------
// Time for a source's reader thread, so the same driver runs in real time (serve, replay at
// speed 1) or as fast as possible (bench, tests, replay at speed 0) without changing its code.
// A source stamps host_t_ns from its clock; with a VirtualClock the stamps are the scheduled times.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual int64_t now_ns() const = 0;
  // Waits until now_ns() >= t_ns or stop is requested. Returns false when stopped first.
  virtual bool sleep_until(int64_t t_ns, std::stop_token stop) = 0;
  // now_ns() is this machine's steady clock (core::now_ns()), not a time line of the source's own.
  virtual bool is_host_clock() const { return false; }
};

// core::now_ns() (std::chrono::steady_clock); sleeps are interruptible by the stop token.
class SteadyClock final : public Clock {
 public:
  int64_t now_ns() const override;
  bool sleep_until(int64_t t_ns, std::stop_token stop) override;
  bool is_host_clock() const override { return true; }
};

// As fast as possible: sleep_until(t) returns at once and moves the time to max(now, t).
// One per source (its time advances only by its own thread's sleeps); thread-safe to read.
class VirtualClock final : public Clock {
 public:
  explicit VirtualClock(int64_t start_ns = 0) : t_ns_(start_ns) {}
  int64_t now_ns() const override { return t_ns_.load(std::memory_order_acquire); }
  bool sleep_until(int64_t t_ns, std::stop_token stop) override;
  void advance_to(int64_t t_ns);  // never moves backwards

 private:
  std::atomic<int64_t> t_ns_;
};

// speed > 0: a SteadyClock (the source paces stream time by 1/speed, see Pacer); speed == 0: a
// VirtualClock starting at core::now_ns(), so stamps look like live ones.
std::unique_ptr<Clock> make_clock(double speed);

// Paces a stream time line (e.g. a recording's host_t_ns) on a clock at `speed` x real time:
// wait(t) sleeps until clock_start + (t - stream_start) / speed. speed 0: no waiting at all.
class Pacer {
 public:
  Pacer(Clock& clock, double speed) : clock_(clock), speed_(speed) {}
  bool wait(int64_t stream_t_ns, std::stop_token stop);  // false when stopped
  void restart() { started_ = false; }                   // e.g. when a replay loops
  bool started() const { return started_; }

 private:
  Clock& clock_;
  double speed_;
  bool started_ = false;
  int64_t stream_start_ns_ = 0;
  int64_t clock_start_ns_ = 0;
};

// A driver thread's body. An exception escaping it (a driver bug, an unexpected I/O error) would
// call std::terminate and take the daemon, and the open recording's last chunk, with it; instead it
// becomes a kError event (kind "thread_failed") on the sink and a log line, and the source ends.
// Returns false when the body threw.
bool run_driver_thread(const std::string& source, SampleSink& sink, const std::function<void()>& body) noexcept;

// ---------------------------------------------------------------------------------------------
// What a source expects to deliver (known up front for sim/replay; may be empty for a device
// whose sensors are discovered when they connect: the daemon then creates rings on first sample).
struct ImuSensorInfo {
  core::ImuLocation location = core::ImuLocation::H;
  uint32_t sensor_id = 0;
  double rate_hz = 0.0;  // nominal; 0 when unknown
};

struct CameraInfo {
  uint32_t camera_id = 0;
  uint32_t width = 0;
  uint32_t height = 0;
  stream::PixelFormat format = stream::PixelFormat::kUnknown;
  double rate_hz = 0.0;
};

// Life cycle (two-phase, STYLE.md "Monado"): construct (validates config, opens nothing that
// needs a thread) -> start(sink) starts the reader thread (a std::jthread, one per device) ->
// stop() requests stop and joins; after it returns no sink method is called again -> destroy.
// The destructor calls stop(). start() after stop() is not supported. `sink` must outlive stop().
class ImuSource {
 public:
  virtual ~ImuSource() = default;
  virtual std::string name() const = 0;  // e.g. "sim", "replay"
  virtual std::vector<ImuSensorInfo> sensors() const { return {}; }
  virtual void start(SampleSink& sink) = 0;
  virtual void stop() = 0;
  virtual bool finished() const = 0;  // the reader thread has ended by itself (kEndOfStream sent)
  virtual DriverStats stats() const = 0;
  // Its host_t_ns stamps are this machine's steady clock at about the time each sample is pushed (a device, a
  // simulation paced at speed 1). False for recorded or virtual stamps and for a pace faster or slower than
  // real time: the daemon then measures no sample-to-publish latency and ages sensors on the data's clock.
  virtual bool live_stamps() const { return true; }
};

class CameraSource {
 public:
  virtual ~CameraSource() = default;
  virtual std::string name() const = 0;
  virtual std::vector<CameraInfo> cameras() const { return {}; }
  virtual void start(SampleSink& sink) = 0;
  virtual void stop() = 0;
  virtual bool finished() const = 0;
  virtual DriverStats stats() const = 0;
};

// ---------------------------------------------------------------------------------------------
// What a factory gets: the driver's `options:` block and where it came from, so config errors
// name file:line:key (core::ConfigReader). The daemon fills it from daemon::DriverEntry.
struct DriverOptions {
  YAML::Node options;       // may be null/undefined: all defaults
  std::string source_file;  // the config file, for error messages ("<string>" when none)
  int line = 0;             // the line of the driver entry, for errors about the block as a whole
  // Optional: a clock the source must use instead of the one its `speed` option picks (tests,
  // or a daemon that wants every source on one virtual time line). Not owned; outlives the source.
  Clock* clock = nullptr;
  // Dotted key of the block in its file, e.g. "imu[0].options", for error messages. Last, so that
  // aggregate initialisation {options, file, line, clock} stays valid.
  std::string key_path = "options";
};

// A reader over the options block (an empty map when there is none), so every error, also one a
// factory raises later with fail(key, ...), names file:line:key of what it is about.
core::ConfigReader options_reader(const DriverOptions& opt);

}  // namespace ego4o::drivers
