// A recording in progress: RecordingWriter on its own thread behind a bounded queue (docs/RECORDING.md).
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "daemon/daemon_config.h"
#include "drivers/replay/recording.h"
#include "pipeline/stream/ring_buffer.h"

namespace ego4o::runtime {

struct RecorderStats {
  std::string path;
  int64_t started_t_ns = 0;
  uint64_t records = 0;  // written to the file (flushed chunks)
  uint64_t bytes = 0;    // file size so far
  uint64_t queued = 0;   // waiting for the writer thread
  uint64_t dropped = 0;  // refused by a full queue (never in lossless mode)
  uint64_t lost = 0;     // never written because of the I/O error: the open chunk's and every later record
  std::string error;     // the first I/O error; the writer stops writing after it
};

// The pipeline thread pushes every record in the order it fed the resampler (docs/RECORDING.md
// "Writing"); the writer thread writes, flushing a chunk at least every flush_interval_s, so a
// crash of the process loses at most the open chunk. Queue: record.queue_capacity records; when
// full a live daemon drops the newest record (counted: a stalled disk must not stall capture),
// a lossless (deterministic) one blocks the pipeline instead.
class Recorder {
 public:
  // Creates the file (its parent directories too) and starts the writer thread. Throws
  // replay::RecordingError naming the path when it cannot be created.
  Recorder(const std::string& path, const daemon::RecordSection& opt, bool lossless, int64_t start_t_ns);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  void push(replay::Record r);
  // Closes the queue; the writer drains it, flushes and writes the footer; joins. Idempotent.
  void stop();

  RecorderStats stats() const;
  const std::string& path() const { return path_; }

 private:
  void run(std::stop_token st);
  void publish_stats();

  std::string path_;
  int64_t started_t_ns_;
  bool lossless_;
  std::unique_ptr<replay::RecordingWriter> writer_;
  stream::BoundedQueue<replay::Record> queue_;
  std::atomic<uint64_t> records_{0};
  std::atomic<uint64_t> bytes_{0};
  std::atomic<uint64_t> dropped_{0};
  std::atomic<uint64_t> lost_{0};
  mutable std::mutex error_mu_;
  std::string error_;
  std::jthread thread_;
};

}  // namespace ego4o::runtime
