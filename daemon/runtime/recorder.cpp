// The recorder's writer thread: pops records, writes them, flushes on idle and on stop.
#include "daemon/runtime/recorder.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>

namespace ego4o::runtime {

namespace {

replay::WriterOptions writer_options(const daemon::RecordSection& opt) {
  replay::WriterOptions w;
  w.flush_interval_s = opt.flush_interval_s;
  w.flush_records = static_cast<size_t>(opt.flush_records);
  w.sync = opt.sync;
  return w;
}

std::unique_ptr<replay::RecordingWriter> open_writer(const std::string& path, const daemon::RecordSection& opt,
                                                     int64_t start_t_ns) {
  const auto parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);  // the writer reports a failure to open
  return std::make_unique<replay::RecordingWriter>(path, writer_options(opt), start_t_ns);
}

}  // namespace

Recorder::Recorder(const std::string& path, const daemon::RecordSection& opt, bool lossless, int64_t start_t_ns)
    : path_(path),
      started_t_ns_(start_t_ns),
      lossless_(lossless),
      writer_(open_writer(path, opt, start_t_ns)),
      queue_(static_cast<size_t>(opt.queue_capacity),
             lossless ? stream::Overflow::kBlock : stream::Overflow::kDropNewest) {
  publish_stats();
  thread_ = std::jthread([this](std::stop_token st) { run(st); });
}

Recorder::~Recorder() { stop(); }

void Recorder::push(replay::Record r) {
  if (!queue_.push(std::move(r)) && !queue_.closed()) dropped_.fetch_add(1, std::memory_order_relaxed);
}

void Recorder::stop() {
  queue_.close();
  if (thread_.joinable()) thread_.join();
}

void Recorder::publish_stats() {
  const auto& s = writer_->stats();
  records_.store(s.records, std::memory_order_relaxed);
  bytes_.store(s.bytes, std::memory_order_relaxed);
}

void Recorder::run(std::stop_token) {
  // Not stopped by the token: stop() closes the queue, and everything queued is still written.
  bool failed = false;
  auto fail = [&](const std::exception& e) {
    {
      std::lock_guard lock(error_mu_);
      if (error_.empty()) error_ = e.what();
    }
    spdlog::error("recording {}: {}; no further records are written (counted as recording_lost)", path_, e.what());
    failed = true;
    lost_.fetch_add(writer_->abandon(), std::memory_order_relaxed);
  };
  const auto idle = std::chrono::milliseconds(100);
  while (true) {
    auto r = queue_.pop_for(idle);
    if (!r) {
      if (queue_.finished()) break;
      if (!failed) {
        try {
          writer_->maybe_flush();
        } catch (const std::exception& e) {
          fail(e);
        }
      }
      publish_stats();
      continue;
    }
    if (failed) {  // drain, so that a blocked producer is released
      lost_.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    try {
      std::visit(
          [&](const auto& v) {
            using T = std::decay_t<decltype(v)>;
            if constexpr (std::is_same_v<T, replay::TextRecord>) {
              writer_->write_text(v.type, v.host_t_ns, v.kind, v.text);
            } else {
              writer_->write(v);
            }
          },
          *r);
    } catch (const std::exception& e) {
      fail(e);
    }
    publish_stats();
  }
  if (!failed) {
    try {
      writer_->close();
    } catch (const std::exception& e) {
      fail(e);
    }
  }
  publish_stats();
}

RecorderStats Recorder::stats() const {
  RecorderStats s;
  s.path = path_;
  s.started_t_ns = started_t_ns_;
  s.records = records_.load(std::memory_order_relaxed);
  s.bytes = bytes_.load(std::memory_order_relaxed);
  s.queued = queue_.size();
  s.dropped = dropped_.load(std::memory_order_relaxed);
  s.lost = lost_.load(std::memory_order_relaxed);
  std::lock_guard lock(error_mu_);
  s.error = error_;
  return s;
}

}  // namespace ego4o::runtime
