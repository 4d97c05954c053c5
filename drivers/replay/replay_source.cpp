// The `replay` driver: a reader thread that re-emits a recording's records, paced on their timestamps.
#include "drivers/replay/replay_source.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include "pipeline/core/clock.h"
#include "pipeline/core/config.h"

namespace ego4o::drivers {
namespace {

// A sample or frame further than this from both its neighbours in the file is a stamp outlier (play_pass).
constexpr int64_t kMaxStampJumpNs = core::kNsPerSecond;

// The kError event's kind for a pass that left something out, most serious cause first.
const char* damage_kind(const replay::ReadReport& rep) {
  if (rep.header_damaged) return "damaged_header";
  if (!rep.clean_end) return "truncated";
  if (rep.bytes_after_footer > 0 && rep.chunks_discarded == 1) return "after_footer";
  return "damaged_chunks";  // salvage skipped chunks and still reached the footer
}

}  // namespace

void ReplayConfig::validate() const {
  if (path.empty()) throw std::invalid_argument("ReplayConfig.path must name a recording file");
  if (!(speed >= 0) || !std::isfinite(speed))
    throw std::invalid_argument("ReplayConfig.speed must be >= 0 (0 = as fast as possible)");
  if ((locations & core::kAllImus) == 0)
    throw std::invalid_argument("ReplayConfig.locations must name at least one sensor");
}

ReplayConfig load_replay_config(const DriverOptions& opt) {
  core::ConfigReader r = options_reader(opt);
  ReplayConfig c;
  r.require("path", c.path);
  r.check(!c.path.empty(), "path", "must name a recording file");
  r.get("speed", c.speed);
  r.check(c.speed >= 0 && std::isfinite(c.speed), "speed", "must be >= 0 (0 = as fast as possible)");
  r.get("loop", c.loop);
  r.get("skip_corrupt_chunks", c.skip_corrupt_chunks);
  r.get("imu", c.imu);
  r.get("camera", c.camera);
  r.get("text", c.text);
  r.get("mark_synthetic", c.mark_synthetic);
  if (r.has("locations")) {
    const YAML::Node n = r.raw("locations");
    if (!n.IsSequence()) r.fail("locations", "must be a list such as [H, LW, RW, LP, RP]");
    c.locations = 0;
    for (const auto& item : n) {
      const std::string code = item.IsScalar() ? item.as<std::string>() : std::string();
      const auto loc = core::parse_imu_location(code);
      if (!loc) r.fail("locations", "has '" + code + "'; known: H, LW, RW, LP, RP");
      c.locations |= 1u << core::index_of(*loc);
    }
    r.check(c.locations != 0, "locations", "must name at least one sensor");
  }
  r.finish();
  return c;
}

ReplaySource::ReplaySource(ReplayConfig cfg, Clock* clock) : cfg_(std::move(cfg)) {
  cfg_.validate();
  first_reader_ = std::make_unique<replay::RecordingReader>(cfg_.path, replay::ReaderOptions{cfg_.skip_corrupt_chunks});
  if (clock) {
    clock_ = clock;
  } else {
    owned_clock_ = make_clock(cfg_.speed);
    clock_ = owned_clock_.get();
  }
}

ReplaySource::~ReplaySource() { stop(); }

void ReplaySource::start(SampleSink& sink) {
  if (started_) throw std::logic_error("replay: start() called twice");
  started_ = true;
  spdlog::info("replay: {} at speed {}{}", cfg_.path, cfg_.speed, cfg_.loop ? ", looping" : "");
  thread_ = std::jthread([this, &sink](std::stop_token stop) {
    if (!run_driver_thread(name(), sink, [&] { run(stop, sink); })) finished_.store(true, std::memory_order_release);
  });
}

void ReplaySource::stop() {
  if (thread_.joinable()) {
    thread_.request_stop();
    thread_.join();
  }
}

replay::ReadReport ReplaySource::report() const {
  std::lock_guard lock(report_mutex_);
  return report_;
}

void ReplaySource::run(std::stop_token stop, SampleSink& sink) {
  Pacer pacer(*clock_, cfg_.speed);  // one pacer across passes: shifted stamps keep it on time
  for (uint64_t pass = 0;; ++pass) {
    std::unique_ptr<replay::RecordingReader> reader = std::move(first_reader_);
    if (!reader) {
      try {
        reader = std::make_unique<replay::RecordingReader>(cfg_.path, replay::ReaderOptions{cfg_.skip_corrupt_chunks});
      } catch (const replay::RecordingError& e) {  // the file went away between passes
        DriverEvent ev{DriverEventType::kError, name(), {}, {}, 0, last_t_ns_, 0, "replay", e.what()};
        sink.push_event(ev);
        break;
      }
    }
    PassCounts counts;
    if (!play_pass(stop, sink, pacer, *reader, counts)) return;
    const replay::ReadReport rep = reader->report();
    {
      std::lock_guard lock(report_mutex_);
      report_ = rep;
    }
    passes_.fetch_add(1, std::memory_order_acq_rel);
    if (!rep.clean_end || !rep.stop_reason.empty()) {
      // A crash-truncated file is normal (docs/RECORDING.md), damage is not: either way, say what was left out,
      // then go on. The runtime prefixes an event's text with its source ("replay: ..."), so the text does not.
      const std::string what = cfg_.path + ": " + std::to_string(rep.chunks) + " chunk(s), " +
                               std::to_string(rep.records) + " record(s) replayed; " +
                               std::to_string(rep.bytes_discarded) + " byte(s) in " +
                               std::to_string(rep.chunks_discarded) + " chunk(s) discarded (" + rep.stop_reason + ")" +
                               (cfg_.skip_corrupt_chunks || rep.chunks_discarded <= 1
                                    ? ""
                                    : "; intact chunks after the damage are left out, --salvage reads them");
      spdlog::warn("replay: {}", what);
      DriverEvent ev{DriverEventType::kError, name(), {}, {}, 0, last_t_ns_, 0, damage_kind(rep), what};
      sink.push_event(ev);
    }
    if (!cfg_.loop || rep.records == 0) break;
    if (counts.delivered == 0) {
      // Nothing paces a pass without samples: looping it would replay its text records as fast as the
      // file can be read, for ever.
      const std::string what = cfg_.path + ": not looped: a pass delivered no IMU sample or camera frame (" +
                               (counts.in_file == 0 ? std::string("the recording holds none")
                                                    : "the imu, camera and locations options leave none") +
                               ")";
      spdlog::warn("replay: {}", what);
      sink.push_event(DriverEvent{DriverEventType::kError, name(), {}, {}, 0, last_t_ns_, 0, "replay", what});
      break;
    }
  }
  DriverEvent ev{DriverEventType::kEndOfStream, name(), {}, {}, 0, last_t_ns_, 0, "", cfg_.path};
  sink.push_event(ev);
  finished_.store(true, std::memory_order_release);
}

bool ReplaySource::play_pass(std::stop_token stop, SampleSink& sink, Pacer& pacer, replay::RecordingReader& reader,
                             PassCounts& counts) {
  int64_t t_min = std::numeric_limits<int64_t>::max();
  int64_t t_max = std::numeric_limits<int64_t>::min();
  uint64_t imu_count = 0;
  uint64_t seq_max = 0;
  auto note = [&](int64_t t_ns) {
    t_min = std::min(t_min, t_ns);
    t_max = std::max(t_max, t_ns);
  };
  // Damage is counted as the reader meets it, so the status shows it during a long (or looping) pass.
  uint64_t counted = 0;
  auto count_errors = [&] {
    const auto& rep = reader.report();
    const uint64_t seen = rep.bad_records + rep.chunks_discarded + (rep.header_damaged ? 1 : 0);
    if (seen > counted) {  // the report only grows
      stats_.parse_errors.fetch_add(seen - counted, std::memory_order_relaxed);
      counted = seen;
    }
  };

  // Re-emits one record; false when stopped.
  auto emit = [&](replay::Record& rec) {
    if (auto* s = std::get_if<stream::ImuSample>(&rec)) {
      note(s->host_t_ns);
      seq_max = std::max(seq_max, s->seq);
      ++imu_count;
      ++counts.in_file;
      if (!cfg_.imu || !(cfg_.locations & (1u << core::index_of(s->location)))) return true;
      s->host_t_ns += t_shift_ns_;
      s->device_t_ns += t_shift_ns_;
      s->seq += seq_shift_;
      if (cfg_.mark_synthetic) s->flags |= stream::kImuSynthetic;
      if (!pacer.wait(s->host_t_ns, stop)) return false;
      last_t_ns_ = s->host_t_ns;
      sink.push_imu(*s);
      ++counts.delivered;
      stats_.samples.fetch_add(1, std::memory_order_relaxed);
    } else if (auto* f = std::get_if<stream::CameraFrame>(&rec)) {
      note(f->host_t_ns);
      seq_max = std::max(seq_max, f->seq);
      ++counts.in_file;
      if (!cfg_.camera) return true;
      f->host_t_ns += t_shift_ns_;
      f->device_t_ns += t_shift_ns_;
      f->seq += seq_shift_;
      if (!pacer.wait(f->host_t_ns, stop)) return false;
      last_t_ns_ = f->host_t_ns;
      sink.push_frame(*f);
      ++counts.delivered;
      stats_.samples.fetch_add(1, std::memory_order_relaxed);
    } else if (auto* t = std::get_if<replay::TextRecord>(&rec)) {
      if (!cfg_.text) return true;
      const int64_t t_ns = t->host_t_ns + t_shift_ns_;
      // Text ahead of the first sample (the config and description written when recording started) goes
      // out at once: its stamp comes from the recorder's data clock, which may not have started yet (0),
      // and pacing from it would sleep for the recording machine's uptime.
      if (pacer.started() && !pacer.wait(t_ns, stop)) return false;
      last_t_ns_ = t_ns;
      DriverEvent ev;
      ev.type = DriverEventType::kRecordedText;
      ev.source = name();
      ev.host_t_ns = t_ns;
      ev.record_type = static_cast<uint16_t>(t->type);
      ev.kind = t->kind;
      ev.text = t->text;
      sink.push_event(ev);
    }
    return !stop.stop_requested();
  };

  // Each IMU sample or camera frame waits until the next one is read (the text records between them wait
  // with it), so that an isolated stamp far off the recording's time line can be left out. The recorder
  // writes in the order the pipeline took the samples, within milliseconds of host-time order, so a record
  // more than kMaxStampJumpNs from both its neighbours, while they are within that of each other, cannot be
  // a recorded sample's stamp. Passed on, a stamp a day ahead would make the pacer sleep for that day
  // (speed 1), make every later sample late in the pipeline, and stretch a loop's time shift by a day. At the
  // file's ends the one neighbour decides. Two such stamps in a row are not isolated and go through.
  std::optional<replay::Record> held;
  int64_t held_t_ns = 0;
  uint64_t held_index = 0, timed_read = 0;
  std::vector<replay::Record> held_text;  // text records read after `held`, in file order
  std::optional<int64_t> kept_t_ns;       // stamp of the last sample or frame let through
  auto far = [](int64_t a, int64_t b) {
    return std::abs(static_cast<long double>(a) - static_cast<long double>(b)) > kMaxStampJumpNs;
  };
  auto decide = [&](std::optional<int64_t> next_t_ns) {
    const bool isolated = (kept_t_ns || next_t_ns) && (!kept_t_ns || far(held_t_ns, *kept_t_ns)) &&
                          (!next_t_ns || far(held_t_ns, *next_t_ns)) &&
                          (!kept_t_ns || !next_t_ns || !far(*kept_t_ns, *next_t_ns));
    if (!isolated) {
      kept_t_ns = held_t_ns;
      if (!emit(*held)) return false;
    } else {
      stats_.parse_errors.fetch_add(1, std::memory_order_relaxed);
      if (stamp_outliers_++ == 0) {
        const int64_t ref_t_ns = kept_t_ns ? *kept_t_ns : *next_t_ns;
        const std::string what = fmt::format(
            "{}: skipped {} stamped {} ns (sample or frame {} of the file), {:+.3f} s off the recording's time "
            "line; further ones are only counted (driver_parse_error)",
            cfg_.path, std::holds_alternative<stream::ImuSample>(*held) ? "an IMU sample" : "a camera frame", held_t_ns,
            held_index, static_cast<double>((static_cast<long double>(held_t_ns) - ref_t_ns) / 1e9L));
        spdlog::warn("replay: {}", what);
        sink.push_event(DriverEvent{DriverEventType::kError, name(), {}, {}, 0, last_t_ns_, 0, "stamp_outlier", what});
      }
    }
    held.reset();
    for (auto& t : held_text) {
      if (!emit(t)) return false;
    }
    held_text.clear();
    return true;
  };

  while (auto rec = reader.next()) {
    count_errors();
    const auto* s = std::get_if<stream::ImuSample>(&*rec);
    const auto* f = std::get_if<stream::CameraFrame>(&*rec);
    if (!s && !f) {
      if (held) {
        held_text.push_back(std::move(*rec));
      } else if (!emit(*rec)) {
        return false;
      }
      continue;
    }
    const int64_t t_ns = s ? s->host_t_ns : f->host_t_ns;
    if (held && !decide(t_ns)) return false;
    held = std::move(*rec);
    held_t_ns = t_ns;
    held_index = timed_read++;
    if (stop.stop_requested()) return false;
  }
  if (held && !decide(std::nullopt)) return false;
  count_errors();  // a torn tail is found by the last read
  if (t_max >= t_min) {
    const int64_t span = t_max - t_min;
    const int64_t gap = imu_count > 1 ? span / static_cast<int64_t>(imu_count - 1) : core::kNsPerSecond / 100;
    t_shift_ns_ += span + std::max<int64_t>(gap, 1);
    seq_shift_ += seq_max + 1;
  }
  return true;
}

std::unique_ptr<ImuSource> make_replay_source(const DriverOptions& opt) {
  ReplayConfig cfg = load_replay_config(opt);
  try {
    return std::make_unique<ReplaySource>(std::move(cfg), opt.clock);
  } catch (const replay::RecordingError& e) {
    options_reader(opt).fail("path", std::string("cannot be replayed: ") + e.what());
  }
}

}  // namespace ego4o::drivers
