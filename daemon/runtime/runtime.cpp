// The daemon runtime: construction, the pipeline and inference threads, control commands, status, ordered shutdown.
#include "daemon/runtime/runtime.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <ctime>
#include <filesystem>
#include <zmq.hpp>

#include "daemon/runtime/config_map.h"
#include "daemon/runtime/messages.h"
#include "daemon/version.h"
#include "drivers/registry.h"
#include "pipeline/core/clock.h"
#include "pipeline/core/config.h"
#include "pipeline/core/utf8.h"
#include "proto/topics.h"

namespace ego4o::runtime {

namespace {

constexpr auto kPipelineWait =
    std::chrono::milliseconds(10);  // silence fallback and stale checks tick at least this often

// A live-stamped sample this far ahead of the host clock is refused (Status error future_sample). The
// resampler's frame clock is the newest stamp, so one sample stamped an hour ahead would make every later
// sample late and stop the poses for that hour. Real stamps lag their arrival (core::DeviceClockMapper), and
// the sim's stamp noise stays below half a sample period.
constexpr int64_t kMaxFutureStampNs = core::kNsPerSecond;

std::string loc_code(int i) { return std::string(core::kImuLocationCodes[i]); }

std::string default_recording_name(const std::string& dir) {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, "ego4o-%Y%m%d-%H%M%S", &tm);
  const std::string stem = dir.empty() ? std::string(buf) : dir + "/" + buf;
  // Two recordings started within one second get -1, -2, ... (the writer refuses to overwrite).
  std::string path = stem + ".e4rec";
  std::error_code ec;  // an unreadable dir: the writer's own error says why, inside the caller's try
  for (int n = 1; std::filesystem::exists(path, ec) && n < 1000; ++n) path = stem + "-" + std::to_string(n) + ".e4rec";
  return path;
}

}  // namespace

struct Runtime::Command {
  enum class Kind { kCalibrate, kStartRecording, kStopRecording, kSetDescription, kSetActiveSensors };
  Kind kind = Kind::kCalibrate;
  std::string text;
  uint32_t mask = 0;
  std::promise<std::string> done;  // the error, empty on success
  // Who owns the command: the pipeline takes it (kQueued -> kTaken) or the control thread withdraws it
  // after its timeout (kQueued -> kWithdrawn), never both, so a client told "busy" knows it did not run.
  enum State : int { kQueued, kTaken, kWithdrawn };
  std::atomic<int> state{kQueued};
};

// ---------------------------------------------------------------------------------------------
// Construction

Runtime::Runtime(RuntimeOptions opt)
    : opt_(std::move(opt)),
      cfg_(opt_.config),
      lossless_(opt_.config.stream.deterministic),
      started_t_ns_(core::now_ns()),
      resampler_(resampler_config(opt_.config)),
      calibrator_(calibration_config(opt_.config), resampler_config(opt_.config).frame_rate_hz),
      tokenizer_(tokenizer_config(opt_.config)),
      inference_queue_(static_cast<size_t>(opt_.config.stream.inference_queue),
                       opt_.config.stream.deterministic ? stream::Overflow::kBlock : stream::Overflow::kDropOldest),
      commands_(16, stream::Overflow::kDropNewest) {
  // The estimator first: a missing model is the likeliest error, and its warm-up the slowest step.
  if (cfg_.model.kind == "capture") {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(std::filesystem::path(cfg_.model.dir) / "model.json", ec)) {
      throw core::ConfigError(cfg_.source_file, cfg_.model.dir_line, "model.dir",
                              "names '" + cfg_.model.dir + "', which holds no model.json (a relative path starts " +
                                  "at the working directory, " + std::filesystem::current_path(ec).string() + ")");
    }
  }
  estimator_ = opt_.estimators.make(estimator_spec(cfg_));
  estimator_->warm_up();
  spdlog::info("estimator: {} ({})", estimator_->name(), cfg_.model.kind == "capture" ? cfg_.model.dir : "no model");

  sink_ = std::make_unique<IngestSink>(static_cast<size_t>(cfg_.stream.ring_capacity), lossless_);
  for (size_t k = 0; k < cfg_.imu.size(); ++k) {
    const auto& e = cfg_.imu[k];
    drivers::DriverOptions o{e.options, cfg_.source_file, e.line, nullptr, fmt::format("imu[{}].options", k)};
    imu_sources_.push_back(drivers::make_imu_source(e.driver, o));
  }
  for (size_t k = 0; k < cfg_.camera.size(); ++k) {
    const auto& e = cfg_.camera[k];
    drivers::DriverOptions o{e.options, cfg_.source_file, e.line, nullptr, fmt::format("camera[{}].options", k)};
    camera_sources_.push_back(drivers::make_camera_source(e.driver, o));
  }
  for (auto& s : opt_.extra_sources) imu_sources_.push_back(std::move(s));
  opt_.extra_sources.clear();
  if (imu_sources_.empty()) {
    spdlog::warn("{}: no IMU source configured (imu: []); the poses will carry no sensor input (docs/DRIVERS.md)",
                 cfg_.source_file);
  }
  live_clock_ = opt_.live_clock;
  for (const auto& s : imu_sources_) {
    if (live_clock_ && !s->live_stamps()) {
      // A sim at speed 4 stamps 4 s of motion per second: now - t_ns would read as a negative latency.
      spdlog::info(
          "{}: its stamps are not this machine's clock now (recorded, virtual or paced off real time); "
          "sample-to-publish latency is not measured",
          s->name());
      live_clock_ = false;
    }
  }
  // One source per location: two interleaved into one ring would read as one sensor jumping between two.
  std::array<int, core::kNumImuLocations> owner;
  owner.fill(-1);
  for (size_t k = 0; k < imu_sources_.size(); ++k) {
    for (const auto& info : imu_sources_[k]->sensors()) {
      const int i = core::index_of(info.location);
      if (owner[i] >= 0 && owner[i] != static_cast<int>(k)) {
        throw core::ConfigError(cfg_.source_file, k < cfg_.imu.size() ? cfg_.imu[k].line : 0,
                                "imu[" + std::to_string(k) + "]",
                                "location " + loc_code(i) + " is already read by imu[" + std::to_string(owner[i]) +
                                    "] (" + imu_sources_[owner[i]]->name() + "); each location takes one sensor");
      }
      owner[i] = static_cast<int>(k);
      work_.sensors[i].driver = imu_sources_[k]->name();
      work_.sensors[i].sensor_id = info.sensor_id;
    }
  }
  work_.description = cfg_.description;
  work_.calibration = v1::CALIBRATION_STATE_UNCALIBRATED;

  ctx_ = std::make_unique<zmq::context_t>(1);
  PublisherOptions po;
  po.endpoint = cfg_.publish.pub_endpoint;
  po.send_hwm = cfg_.publish.send_hwm;
  po.nodrop = cfg_.publish.nodrop;
  po.linger_ms = cfg_.publish.linger_ms;
  po.queue_capacity = static_cast<size_t>(cfg_.publish.queue_capacity);
  po.lossless = lossless_;
  po.status_period_s = cfg_.publish.status_period_s;
  po.record_latency = live_clock_;
  try {
    publisher_ = std::make_unique<Publisher>(*ctx_, po, [this](bool close) { return build_status(close); });
  } catch (const zmq::error_t& e) {
    throw std::runtime_error("publish.pub_endpoint " + cfg_.publish.pub_endpoint + ": " + e.what());
  }
  dispatcher_ = std::make_unique<ControlDispatcher>(static_cast<ControlHandler&>(*this),
                                                    static_cast<size_t>(cfg_.publish.max_request_bytes));
  try {
    control_ = std::make_unique<ControlServer>(*ctx_, cfg_.publish.control_endpoint, *dispatcher_);
  } catch (const zmq::error_t& e) {
    throw std::runtime_error("publish.control_endpoint " + cfg_.publish.control_endpoint + ": " + e.what());
  }
  // Resolved now, on this thread (a socket is used by one thread only): tcp://host:0 binds a free port.
  pub_endpoint_ = publisher_->endpoint();
  control_endpoint_ = control_->endpoint();
  if (!cfg_.record.path.empty()) {
    const std::string err = open_recording(cfg_.record.path);
    if (!err.empty()) throw std::runtime_error(err);
  }
  board_ = work_;
}

Runtime::~Runtime() {
  if (running_.load() || pipeline_thread_.joinable()) shutdown_in_order("destroyed");
  // Sockets before the context (their destructors close them; the context then terminates).
  control_.reset();
  publisher_.reset();
  ctx_.reset();
}

std::string Runtime::pub_endpoint() const { return pub_endpoint_; }
std::string Runtime::control_endpoint() const { return control_endpoint_; }

// ---------------------------------------------------------------------------------------------
// Run and stop

void Runtime::request_stop(const std::string& why) {
  {
    std::lock_guard lock(stop_mu_);
    if (!stop_requested_) {
      stop_requested_ = true;
      stop_reason_ = why;
    }
  }
  stop_cv_.notify_all();
}

RunResult Runtime::run(std::optional<double> for_s, SignalWaiter* signals) {
  running_ = true;
  publisher_->start();
  control_->start();
  inference_thread_ = std::jthread([this] { inference_loop(); });
  pipeline_thread_ = std::jthread([this] { pipeline_loop(); });
  spdlog::info("publishing on {} (topics pose, imu, status, event); control on {}", pub_endpoint(), control_endpoint());

  auto wait_step = [&](std::chrono::milliseconds d) -> bool {  // true when a stop is due
    if (signals) {
      if (auto sig = signals->wait(d)) request_stop(*sig == SIGINT ? "SIGINT" : *sig == SIGTERM ? "SIGTERM" : "SIGHUP");
    } else {
      std::unique_lock lock(stop_mu_);
      stop_cv_.wait_for(lock, d, [&] { return stop_requested_; });
    }
    std::lock_guard lock(stop_mu_);
    return stop_requested_;
  };

  // Slow joiners (protocols.md): optionally hold the sources until subscribers are connected.
  if (cfg_.publish.wait_for_subscribers > 0) {
    const int64_t until = core::now_ns() + core::s_to_ns(cfg_.publish.wait_timeout_s);
    spdlog::info("waiting for {} subscription(s) (at most {} s)", cfg_.publish.wait_for_subscribers,
                 cfg_.publish.wait_timeout_s);
    while (publisher_->counters().subscriptions < static_cast<uint64_t>(cfg_.publish.wait_for_subscribers) &&
           core::now_ns() < until) {
      if (wait_step(std::chrono::milliseconds(10))) break;
    }
  }
  publisher_->open();  // what was queued so far (recording started, calibration started) goes out now
  const int64_t sources_t0 = core::now_ns();
  for (auto& s : imu_sources_) s->start(*sink_);
  for (auto& s : camera_sources_) s->start(*sink_);

  while (!wait_step(std::chrono::milliseconds(20))) {
    if (for_s && core::now_ns() - sources_t0 >= core::s_to_ns(*for_s)) {
      request_stop(fmt::format("--for-s {} elapsed", *for_s));
    } else if (opt_.stop_when_sources_finish && !(imu_sources_.empty() && camera_sources_.empty())) {
      bool all = true;
      for (auto& s : imu_sources_) all = all && s->finished();
      for (auto& s : camera_sources_) all = all && s->finished();
      if (all) request_stop("every source finished");
    }
    if (publisher_->failed() || control_->failed()) failed_ = true;
    if (failed_.load()) request_stop("a runtime thread failed");
  }
  std::string reason;
  {
    std::lock_guard lock(stop_mu_);
    reason = stop_reason_;
  }
  // The orderly stop can take a while (a slow drain, a long linger); a second Ctrl-C ends it at once.
  if (signals) signals->allow_forced_quit();
  shutdown_in_order(reason);
  std::lock_guard lock(stop_mu_);
  if (!recording_failure_.empty()) return {1, reason + "; " + recording_failure_};
  return {failed_.load() ? 1 : 0, reason};
}

// Producers first, then each queue drains into the next stage, the recording is closed, and the
// sockets go last (STYLE.md "Shutdown stops producers first, drains, then frees").
void Runtime::shutdown_in_order(const std::string& reason) {
  if (stopping_.exchange(true)) return;
  spdlog::info("stopping: {} (a second Ctrl-C quits at once, losing at most record.flush_interval_s)", reason);
  for (auto& s : imu_sources_) s->stop();  // 1. no sink call after this returns
  for (auto& s : camera_sources_) s->stop();
  sink_->release();    //    (nothing waits any more; belt and braces)
  input_done_ = true;  // 2. the pipeline drains the rings, flushes the resampler,
  sink_->wake();       //    closes the recording and the inference queue
  if (pipeline_thread_.joinable()) pipeline_thread_.join();
  if (inference_thread_.joinable()) inference_thread_.join();  // 3. the last poses reach the publisher
  publisher_->push(make_event(v1::EVENT_KIND_SHUTDOWN, core::now_ns(), reason));
  publisher_->stop();  // 4. drains, last status, closes (linger publish.linger_ms)
  control_->stop();    // 5. last: a `shutdown` request has had its reply
  running_ = false;
  spdlog::info("stopped");
}

// ---------------------------------------------------------------------------------------------
// Control commands (control thread -> pipeline thread)

std::string Runtime::submit(std::shared_ptr<Command> c) {
  auto fut = c->done.get_future();
  if (stopping_.load() || input_done_.load()) return "the daemon is shutting down";
  if (!commands_.try_push(c))
    return commands_.closed() ? "the daemon is shutting down" : "busy: too many commands queued";
  sink_->wake();
  const auto timeout = std::chrono::nanoseconds(core::s_to_ns(cfg_.publish.control_timeout_s));
  if (fut.wait_for(timeout) == std::future_status::ready) return fut.get();
  int queued = Command::kQueued;
  if (c->state.compare_exchange_strong(queued, Command::kWithdrawn)) {
    return "busy: the pipeline did not take the command within publish.control_timeout_s; it was withdrawn "
           "and will not run";
  }
  // Taken just now: it is running, and a command is short (at most a recording's open or close).
  if (fut.wait_for(timeout) == std::future_status::ready) return fut.get();
  return "busy: the command is running but did not finish within publish.control_timeout_s";
}

std::string Runtime::calibrate() {
  auto c = std::make_shared<Command>();
  c->kind = Command::Kind::kCalibrate;
  return submit(c);
}

std::string Runtime::start_recording(const std::string& path) {
  auto c = std::make_shared<Command>();
  c->kind = Command::Kind::kStartRecording;
  c->text = path;
  return submit(c);
}

std::string Runtime::stop_recording() {
  auto c = std::make_shared<Command>();
  c->kind = Command::Kind::kStopRecording;
  return submit(c);
}

std::string Runtime::set_description(const std::string& text) {
  auto c = std::make_shared<Command>();
  c->kind = Command::Kind::kSetDescription;
  c->text = text;
  return submit(c);
}

std::string Runtime::set_active_sensors(uint32_t mask) {
  auto c = std::make_shared<Command>();
  c->kind = Command::Kind::kSetActiveSensors;
  c->mask = mask;
  return submit(c);
}

std::string Runtime::shutdown() {
  request_stop("control shutdown");
  return {};
}

// ---------------------------------------------------------------------------------------------
// Pipeline thread

void Runtime::record(replay::Record r) {
  if (recorder_) recorder_->push(std::move(r));
}

void Runtime::event(v1::EventKind kind, int64_t t_ns, std::string message, std::optional<core::ImuLocation> loc) {
  spdlog::info("event {}: {}", v1::EventKind_Name(kind), message);
  publisher_->push(make_event(kind, t_ns, std::move(message), loc));
}

void Runtime::begin_calibration(const std::string& why) {
  calibrator_.request();
  work_.calibration = v1::CALIBRATION_STATE_WAITING_FOR_STILLNESS;
  work_.calibration_progress = 0.0f;
  // At start no sample has come yet: live, the host clock is the data clock; in a replay 0 says "before the data".
  const int64_t t_ns = work_.data_t_ns != 0 ? work_.data_t_ns : (live_clock_ ? core::now_ns() : 0);
  event(
      v1::EVENT_KIND_CALIBRATION_STARTED, t_ns,
      fmt::format("{}: hold the {} for {:.1f} s", why, cfg_.stream.calibration.pose, cfg_.stream.calibration.window_s));
}

void Runtime::apply_active_sensors(core::ImuMask m, bool rec) {
  if (rec)
    record(replay::TextRecord{replay::RecordType::kEvent, work_.data_t_ns, "set_active_sensors", std::to_string(m)});
  work_.enabled = m & core::kAllImus;
  event(v1::EVENT_KIND_ACTIVE_SENSORS_CHANGED, work_.data_t_ns,
        "enabled sensors: " + (m ? codes_of_mask(m) : std::string("none")));
}

void Runtime::apply_description(const std::string& text, bool rec) {
  if (rec) record(replay::TextRecord{replay::RecordType::kDescription, work_.data_t_ns, "", text});
  work_.description = text;
  event(v1::EVENT_KIND_DESCRIPTION_CHANGED, work_.data_t_ns, text);
}

std::string Runtime::open_recording(const std::string& path_in) {
  if (recorder_) return "already recording to " + recorder_->path();
  const std::string path = path_in.empty() ? default_recording_name(cfg_.record.dir) : path_in;
  std::shared_ptr<Recorder> r;
  try {
    r = std::make_shared<Recorder>(path, cfg_.record, lossless_, core::now_ns());
  } catch (const std::exception& e) {
    return std::string("cannot record: ") + e.what();
  }
  {
    std::lock_guard lock(recorder_mu_);
    recorder_ = r;
  }
  // What a replay needs to start where this recording starts (docs/DAEMON.md "Recording"). Before the
  // first sample the data clock is still 0; a live daemon's data time is the steady clock, so stamp with it.
  const int64_t t = work_.data_t_ns > 0 || lossless_ ? work_.data_t_ns : core::now_ns();
  record(replay::TextRecord{replay::RecordType::kConfig, t, "yaml", cfg_.yaml_text});
  if (!work_.description.empty())
    record(replay::TextRecord{replay::RecordType::kDescription, t, "", work_.description});
  if (work_.enabled != core::kAllImus) {
    record(replay::TextRecord{replay::RecordType::kEvent, t, "set_active_sensors", std::to_string(work_.enabled)});
  }
  event(v1::EVENT_KIND_RECORDING_STARTED, t, path);
  return {};
}

void Runtime::close_recording(const std::string& why) {
  std::shared_ptr<Recorder> r;
  {
    std::lock_guard lock(recorder_mu_);
    r.swap(recorder_);
  }
  if (!r) return;
  r->stop();  // drains, flushes, writes the footer
  const auto st = r->stats();
  event(v1::EVENT_KIND_RECORDING_STOPPED, work_.data_t_ns,
        fmt::format("{} ({}): {} records, {} bytes{}{}{}", st.path, why, st.records, st.bytes,
                    st.dropped ? fmt::format(", {} DROPPED", st.dropped) : "",
                    st.lost ? fmt::format(", {} LOST", st.lost) : "", st.error.empty() ? "" : ", error: " + st.error));
  if (!st.error.empty()) {
    // Capture went on (a full disk must not stop it), but the run did not keep what it was asked to: the
    // exit status says so.
    std::lock_guard lock(stop_mu_);
    if (recording_failure_.empty())
      recording_failure_ = fmt::format("the recording {} failed ({}); {} records lost", st.path, st.error, st.lost);
  }
}

std::string Runtime::apply(Command& c) {
  switch (c.kind) {
    case Command::Kind::kCalibrate:
      record(replay::TextRecord{replay::RecordType::kEvent, work_.data_t_ns, "calibrate", ""});
      begin_calibration("calibrate requested");
      return {};
    case Command::Kind::kStartRecording:
      return open_recording(c.text);
    case Command::Kind::kStopRecording:
      if (!recorder_) return "no recording is running";
      close_recording("stop_recording");
      return {};
    case Command::Kind::kSetDescription:
      apply_description(c.text, true);
      return {};
    case Command::Kind::kSetActiveSensors:
      apply_active_sensors(c.mask, true);
      return {};
  }
  return "unknown command";
}

void Runtime::run_commands() {
  while (auto c = commands_.try_pop()) {
    int queued = Command::kQueued;
    if (!(*c)->state.compare_exchange_strong(queued, Command::kTaken)) continue;  // withdrawn: its client was told
    std::string err;
    try {
      err = apply(**c);
    } catch (const std::exception& e) {
      err = std::string("internal error: ") + e.what();
    }
    update_board();  // the reply's status shows the command's effect
    (*c)->done.set_value(err);
  }
}

// Replayed text records re-apply the commands of the live run at the same place in the sample
// stream (they were recorded between the same batches); config records are informational.
void Runtime::apply_recorded_text(const drivers::DriverEvent& e) {
  const auto type = static_cast<replay::RecordType>(e.record_type);
  if (type == replay::RecordType::kDescription) {
    // The live paths (config, set_description) refuse these, and a replayed one must not reach every Status.
    const bool too_long = e.text.size() > ControlDispatcher::kMaxDescriptionBytes;
    if (too_long || !core::is_valid_utf8(e.text)) {
      ++work_.recorded_bad_records;
      spdlog::warn("{}: description record of {} bytes at t={} ns is {}; skipped (counted as driver_parse_error)",
                   e.source, e.text.size(), e.host_t_ns, too_long ? "over 4096 bytes" : "not UTF-8");
      return;
    }
    apply_description(e.text, true);
  } else if (type == replay::RecordType::kEvent) {
    if (e.kind == "calibrate") {
      record(replay::TextRecord{replay::RecordType::kEvent, work_.data_t_ns, "calibrate", ""});
      begin_calibration("recorded calibrate");
    } else if (e.kind == "set_active_sensors") {
      // The whole text must be a mask of the five bits ("12abc" or "99" is a damaged record).
      unsigned mask = 0;
      const char* end = e.text.data() + e.text.size();
      const auto [ptr, ec] = std::from_chars(e.text.data(), end, mask);
      if (ec == std::errc() && ptr == end && !e.text.empty() && mask <= core::kAllImus) {
        apply_active_sensors(static_cast<core::ImuMask>(mask), true);
      } else {
        ++work_.recorded_bad_records;
        spdlog::warn("{}: bad set_active_sensors record '{}' at t={} ns; skipped (counted as driver_parse_error)",
                     e.source, e.text, e.host_t_ns);
      }
    }
  }
}

void Runtime::poll_frames() {
  frames_.clear();
  // Deterministic runs follow the data clock only (no wall-clock silence fallback), so the
  // frames are a function of the samples' order (resampler.h); the newest host time is a no-op
  // "now" for poll(): frames it would release are already released by their data deadline.
  // Stamps that are not this machine's clock now (a replay, a sim at another speed) are not compared
  // with it: that would release every frame up to today at once and make each recorded sample late.
  // Their silence is measured from the newest sample on: its stamp plus the wall time since it came.
  int64_t now_ns = work_.data_t_ns;
  if (!lossless_) now_ns = live_clock_ ? core::now_ns() : work_.data_t_ns + (core::now_ns() - data_advanced_wall_ns_);
  resampler_.poll(now_ns, frames_);
  for (const auto& f : frames_) process_frame(f);
}

void Runtime::process_frame(const stream::ResampledFrame& f) {
  const core::ImuMask present = f.present_mask();
  for (int i = 0; i < core::kNumImuLocations; ++i) {
    const bool now = present & (1u << i), was = last_present_ & (1u << i);
    const auto loc = static_cast<core::ImuLocation>(i);
    if (now && !was) event(v1::EVENT_KIND_SENSOR_CONNECTED, f.t_ns, loc_code(i) + " present", loc);
    if (was && !now) {
      event(v1::EVENT_KIND_SENSOR_LOST, f.t_ns,
            fmt::format("{} absent (no sample for more than {} s)", loc_code(i), cfg_.stream.stale_after_s), loc);
    }
    // A spare put on in a calibrated sensor's place: its mounting and bias are unknown, so the calibration
    // leaves it out (Calibration::calibrated_for). Said once per sensor.
    const auto& cal = calibrator_.calibration();
    const uint32_t id = f.sensors[i].sensor_id;
    if (now && cal.calibrated(loc) && !cal.calibrated_for(loc, id) && swap_reported_[i] != id) {
      swap_reported_[i] = id;
      event(v1::EVENT_KIND_ERROR, f.t_ns,
            fmt::format("{}: sensor {} is not the calibrated sensor {}; it is left out until the next calibration",
                        loc_code(i), id, cal.sensor(loc).sensor_id),
            loc);
    }
  }
  last_present_ = present;

  const auto ev = calibrator_.feed(f);
  if (ev.outcome == stream::Calibrator::Outcome::kCalibrated) {
    ++world_epoch_;
    event(v1::EVENT_KIND_CALIBRATION_DONE, f.t_ns, ev.message);
  } else if (ev.outcome == stream::Calibrator::Outcome::kFailed) {
    event(v1::EVENT_KIND_CALIBRATION_FAILED, f.t_ns, ev.message);
  }
  const stream::CalibratedFrame cf = calibrator_.calibration().apply(f, work_.enabled);
  work_.active = cf.present_mask();
  ++work_.frames;
  if (cfg_.publish.publish_imu) publisher_->push(to_imu_message(f, cf));
  if (auto step = tokenizer_.push(cf)) {
    ++work_.steps;
    step->world_epoch = world_epoch_;
    inference_queue_.push(std::move(*step));  // live: drop-oldest (counted); deterministic: waits
  }
}

void Runtime::handle_batch(std::vector<IngestItem>& batch, bool last) {
  // docs/RECORDING.md "Writing": the order the resampler sees is the order recorded. Live: by host
  // time (then arrival), which undoes small cross-sensor reordering in one batch. Deterministic:
  // exactly the arrival order, because a replay pushes the recorded order from one thread and must
  // keep it. The rings are drained one after the other while producers go on, so a batch may hold
  // item n + 1 (from a ring drained later) without item n (pushed meanwhile into a ring drained
  // earlier): only the run of consecutive arrival numbers is taken, the rest waits for the next
  // batch. Lossless rings never drop, so every number arrives; the final batch takes all.
  if (lossless_) {
    arrival_.order(batch, last);
  } else {
    std::sort(batch.begin(), batch.end(), [](const IngestItem& a, const IngestItem& b) {
      return a.host_t_ns != b.host_t_ns ? a.host_t_ns < b.host_t_ns : a.order < b.order;
    });
  }
  const int64_t now_ns = live_clock_ ? core::now_ns() : 0;
  for (auto& item : batch) {
    if (auto* s = std::get_if<stream::ImuSample>(&item.value)) {
      const int i = core::index_of(s->location);
      if (live_clock_ && s->host_t_ns > now_ns + kMaxFutureStampNs) {
        if (work_.future_samples++ == 0) {
          spdlog::warn(
              "{}: refused a sample stamped {:.3f} s ahead of this machine's clock; further ones are "
              "only counted (future_sample)",
              loc_code(i), core::ns_to_s(s->host_t_ns - now_ns));
        }
        continue;
      }
      auto& sb = work_.sensors[i];
      auto& seq = seq_[i];
      const uint64_t newest_seq = seq.newest();
      const auto arrival = seq.accept(s->seq);
      sb.seq = seq.counts();
      if (arrival == stream::SeqTracker::Arrival::kReset && work_.seq_resets++ == 0) {
        spdlog::warn(
            "{}: sequence number jumped from {} to {}: taken as a counter reset (seq_reset), not as "
            "lost samples; further ones are only counted",
            loc_code(i), newest_seq, s->seq);
      }
      if (arrival == stream::SeqTracker::Arrival::kDuplicate) {
        if (work_.seq_duplicates++ == 0) {
          spdlog::warn(
              "{}: refused a second sample numbered {} (a retransmission?); further ones are only counted "
              "(seq_duplicate)",
              loc_code(i), s->seq);
        }
        continue;
      }
      sb.seen = true;
      sb.sensor_id = s->sensor_id;
      ++sb.samples;
      sb.last_host_t_ns = std::max(sb.last_host_t_ns, s->host_t_ns);
      if (s->host_t_ns > work_.data_t_ns) {
        work_.data_t_ns = s->host_t_ns;
        data_advanced_wall_ns_ = core::now_ns();
      }
      resampler_.add(*s);
      record(*s);
    } else if (auto* f = std::get_if<stream::CameraFrame>(&item.value)) {
      record(*f);
    } else if (auto* e = std::get_if<drivers::DriverEvent>(&item.value)) {
      switch (e->type) {
        case drivers::DriverEventType::kRecordedText:
          poll_frames();  // the frames the preceding samples decide come first, as in the live run
          apply_recorded_text(*e);
          break;
        case drivers::DriverEventType::kError:
          ++work_.driver_errors;
          event(v1::EVENT_KIND_ERROR, e->host_t_ns, e->source + ": " + e->text,
                e->location ? std::optional<core::ImuLocation>(*e->location) : std::nullopt);
          break;
        case drivers::DriverEventType::kEndOfStream:
          ++work_.end_of_streams;
          spdlog::info("{}: end of stream {}", e->source, e->text);
          break;
        case drivers::DriverEventType::kConnected:
        case drivers::DriverEventType::kDisconnected:
          // Presence events come from the resampled frames (process_frame), the same in replays.
          spdlog::debug("{}: {} {}", e->source,
                        e->type == drivers::DriverEventType::kConnected ? "connected" : "disconnected", e->text);
          break;
      }
    }
  }
}

void Runtime::update_board() {
  const auto& rs = resampler_.stats();
  work_.frames_skipped = rs.frames_skipped;
  work_.frames_on_silence = rs.frames_on_silence;
  work_.frames_discarded = tokenizer_.stats().frames_discarded;
  work_.late = work_.resampler_duplicates = work_.resampler_overflow = 0;
  for (int i = 0; i < core::kNumImuLocations; ++i) {
    auto& sb = work_.sensors[i];
    sb.late = rs.sensors[i].late;
    work_.resampler_duplicates += rs.sensors[i].duplicates;
    work_.resampler_overflow += rs.sensors[i].overflow;
    sb.present = last_present_ & (1u << i);
    sb.calibrated = calibrator_.calibration().calibrated_for(static_cast<core::ImuLocation>(i), sb.sensor_id);
    work_.late += sb.late;
  }
  if (calibrator_.pending()) {
    work_.calibration = v1::CALIBRATION_STATE_WAITING_FOR_STILLNESS;
    work_.calibration_progress = static_cast<float>(calibrator_.progress());
  } else {
    work_.calibration =
        calibrator_.has_calibration() ? v1::CALIBRATION_STATE_CALIBRATED : v1::CALIBRATION_STATE_UNCALIBRATED;
    work_.calibration_progress = 0.0f;
  }
  std::lock_guard lock(board_mu_);
  board_ = work_;
}

void Runtime::pipeline_loop() {
  std::vector<IngestItem> batch;
  try {
    if (cfg_.stream.calibration.at_start) begin_calibration("at start");
    update_board();
    while (true) {
      const bool last = input_done_.load();  // read before draining: every push before the stop is drained
      run_commands();
      if (!last) sink_->wait(kPipelineWait);
      batch.clear();
      sink_->drain(batch);
      handle_batch(batch, last);
      poll_frames();
      update_board();
      if (last) break;
    }
    // End of input: every frame up to the newest sample, as if its deadline had passed.
    frames_.clear();
    resampler_.flush(frames_);
    for (const auto& f : frames_) process_frame(f);
  } catch (const std::exception& e) {
    spdlog::error("pipeline thread failed: {}", e.what());
    failed_ = true;
    request_stop("pipeline failure");
    // Keep draining so that lossless sources are never left waiting.
    sink_->release();
  }
  close_recording("daemon stopping");
  update_board();
  inference_queue_.close();
  // Closed first, so a command submitted from now on is refused at once, not answered "busy" after
  // publish.control_timeout_s (which would also hold up the control thread's stop).
  commands_.close();
  while (auto c = commands_.try_pop()) (*c)->done.set_value("the daemon is shutting down");
}

// ---------------------------------------------------------------------------------------------
// Inference thread

void Runtime::inference_loop() {
  const stream::Resampler grid(resampler_config(cfg_));  // frame_time_ns() only: the same grid as the pipeline
  const int num_joints = cfg_.publish.num_joints;
  try {
    while (auto step = inference_queue_.pop()) {
      const int64_t t0 = core::now_ns();
      auto frames = estimator_->push_step(*step);
      model_latency_.record_ns(core::now_ns() - t0);
      for (auto& fr : frames) {
        fr.frame_t_ns = grid.frame_time_ns(fr.frame_index);
        publisher_->push(to_pose_message(fr, num_joints));
      }
    }
  } catch (const std::exception& e) {
    spdlog::error("inference thread failed: {}", e.what());
    failed_ = true;
    request_stop("inference failure");
    while (inference_queue_.pop()) {
    }  // drain so a blocking producer is released
  }
}

// ---------------------------------------------------------------------------------------------
// Status

namespace {

void set_latency(v1::LatencyStats* out, const LatencySummary& s) {
  out->set_p50_ms(s.p50_ms);
  out->set_p90_ms(s.p90_ms);
  out->set_p99_ms(s.p99_ms);
  out->set_max_ms(s.max_ms);
  out->set_count(s.count);
}

void add_error(v1::Status& st, const char* kind, uint64_t n) {
  auto* e = st.add_errors();
  e->set_kind(kind);
  e->set_count(n);
}

}  // namespace

v1::Status Runtime::status() { return build_status(false); }

v1::Status Runtime::build_status(bool close_period) {
  Board b;
  {
    std::lock_guard lock(board_mu_);
    b = board_;
  }
  const int64_t now = core::now_ns();
  const auto ing = sink_->counters();
  const auto pub = publisher_->counters();
  const auto ctl = dispatcher_->counters();

  // Rates and latency percentiles over the status period: the publisher thread closes periods;
  // a control request sees the last closed one.
  LatencySummary lat, model;
  std::array<float, core::kNumImuLocations> rates{};
  {
    std::lock_guard lock(status_mu_);
    if (close_period) {
      const double dt_s = rate_t_ns_ ? core::ns_to_s(now - rate_t_ns_) : cfg_.publish.status_period_s;
      for (int i = 0; i < core::kNumImuLocations; ++i) {
        const uint64_t n = b.sensors[i].samples;
        rate_hz_[i] = (rate_t_ns_ && dt_s > 0) ? static_cast<float>((n - rate_samples_[i]) / dt_s) : 0.0f;
        rate_samples_[i] = n;
      }
      rate_t_ns_ = now;
      lat = publisher_->latency().roll();
      model = model_latency_.roll();
    } else {
      lat = publisher_->latency().last();
      model = model_latency_.last();
    }
    rates = rate_hz_;
  }

  v1::Status st;
  // seq stays 0 here: the publisher numbers the statuses it publishes, and one inside a control Reply is not one.
  st.set_t_ns(now);
  st.set_protocol_version(proto::kProtocolVersion);
  st.set_daemon_version(kVersion);
  st.set_uptime_s(core::ns_to_s(now - started_t_ns_));
  st.set_frame_rate_hz(static_cast<float>(cfg_.stream.model_rate_hz));
  const int64_t age_ref = live_clock_ ? now : b.data_t_ns;
  for (int i = 0; i < core::kNumImuLocations; ++i) {
    const auto& sb = b.sensors[i];
    if (!sb.seen && sb.driver.empty()) continue;
    auto* s = st.add_sensors();
    s->set_location(to_wire(static_cast<core::ImuLocation>(i)));
    s->set_sensor_id(sb.sensor_id);
    s->set_driver(core::to_valid_utf8(sb.driver));
    s->set_present(sb.present);
    s->set_calibrated(sb.calibrated);
    s->set_rate_hz(rates[i]);
    s->set_samples(sb.samples);
    s->set_ring_drops(ing.imu[i].dropped);
    s->set_seq_gaps(sb.seq.gaps);
    s->set_seq_reordered(sb.seq.reordered);
    s->set_seq_duplicates(sb.seq.duplicates);
    s->set_late(sb.late);
    // A sample stamped after age_ref was read (another thread) is 0 ms old, not negative: -1 means "none yet".
    s->set_last_sample_age_ms(
        sb.seen ? static_cast<float>(std::max(0.0, static_cast<double>(age_ref - sb.last_host_t_ns) * 1e-6)) : -1.0f);
  }
  st.set_active_sensors(b.active);
  st.set_enabled_sensors(b.enabled);
  set_latency(st.mutable_latency(), lat);
  set_latency(st.mutable_model_latency(), model);
  {
    std::shared_ptr<Recorder> r;
    {
      std::lock_guard lock(recorder_mu_);
      r = recorder_;
    }
    auto* rec = st.mutable_recording();
    rec->set_active(static_cast<bool>(r));
    if (r) {
      const auto rs = r->stats();
      rec->set_path(core::to_valid_utf8(rs.path));
      rec->set_bytes(rs.bytes);
      rec->set_records(rs.records);
      rec->set_started_t_ns(rs.started_t_ns);
      add_error(st, "recording_drop", rs.dropped);
      add_error(st, "recording_lost", rs.lost);
      add_error(st, "recording_error", rs.error.empty() ? 0 : 1);
    }
  }
  // Stable names (Status.errors); every counter is listed, zero or not, so clients can rely on them.
  add_error(st, "control_parse_error", ctl.parse_errors);
  add_error(st, "control_empty_command", ctl.empty_command);
  add_error(st, "control_wrong_parts", ctl.wrong_parts);
  add_error(st, "control_oversized", ctl.oversized);
  add_error(st, "control_bad_argument", ctl.bad_argument);
  add_error(st, "control_failed", ctl.failed);
  add_error(st, "control_internal_error", ctl.internal_errors);
  add_error(st, "control_handshake_failed", control_->socket_counters().handshake_failures.load());
  add_error(st, "publish_handshake_failed", publisher_->socket_counters().handshake_failures.load());
  add_error(st, "publish_drop", pub.refused);
  add_error(st, "publish_queue_drop", pub.queue_drops);
  add_error(st, "inference_queue_drop", inference_queue_.counters().dropped);
  uint64_t ring = ing.camera.dropped + ing.events.dropped;
  for (const auto& c : ing.imu) ring += c.dropped;
  add_error(st, "ring_drop", ring);
  add_error(st, "resampler_skipped_frames", b.frames_skipped);
  add_error(st, "resampler_silence_frames", b.frames_on_silence);
  add_error(st, "tokenizer_discarded_frames", b.frames_discarded);
  add_error(st, "late_samples", b.late);
  add_error(st, "invalid_sample", ing.invalid);
  add_error(st, "future_sample", b.future_samples);
  add_error(st, "seq_reset", b.seq_resets);
  add_error(st, "seq_duplicate", b.seq_duplicates);
  add_error(st, "resampler_duplicate", b.resampler_duplicates);
  add_error(st, "resampler_overflow", b.resampler_overflow);
  uint64_t drv_drops = 0, drv_parse = 0;
  for (const auto& s : imu_sources_) {
    const auto d = s->stats();
    drv_drops += d.drops;
    drv_parse += d.parse_errors;
  }
  for (const auto& s : camera_sources_) {
    const auto d = s->stats();
    drv_drops += d.drops;
    drv_parse += d.parse_errors;
  }
  add_error(st, "driver_drop", drv_drops);
  add_error(st, "driver_parse_error", drv_parse + b.recorded_bad_records);
  add_error(st, "driver_error", b.driver_errors);
  st.set_calibration(b.calibration);
  st.set_calibration_progress(b.calibration_progress);
  st.set_description(core::to_valid_utf8(b.description));  // every source is checked; this is the backstop
  st.set_poses_published(pub.delivered[0]);
  st.set_publish_drops(pub.refused);
  return st;
}

}  // namespace ego4o::runtime
