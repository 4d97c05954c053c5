// The recording file (docs/RECORDING.md): crash-safe chunked raw inputs; a writer and a verifying reader.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "pipeline/stream/sample.h"

namespace ego4o::replay {

constexpr uint32_t kRecordingVersion = 1;

// Record type ids inside a chunk; never reused (docs/RECORDING.md).
enum class RecordType : uint16_t {
  kImuSample = 1,
  kCameraFrame = 2,  // metadata only
  kConfig = 3,       // the configuration in use (kind: "yaml"), written at start
  kDescription = 4,  // the motion description text, whenever it changes
  kEvent = 5,        // anything else worth replaying (kind: a stable name, e.g. "calibrate")
};

struct TextRecord {
  RecordType type = RecordType::kEvent;
  int64_t host_t_ns = 0;
  std::string kind;
  std::string text;
};

using Record = std::variant<stream::ImuSample, stream::CameraFrame, TextRecord>;

class RecordingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct WriterOptions {
  double flush_interval_s = 0.5;     // a chunk is closed and flushed at least this often while writing
  size_t flush_records = 1000;       // ... or after this many records (~2 s of 5 sensors at 100 Hz)
  size_t max_chunk_bytes = 1 << 20;  // ... or when its payload reaches this size
  bool sync = false;                 // fdatasync after each flush: survives power loss, not only a crash (costs ms)
  std::function<int64_t()> clock;    // host clock for the flush interval; core::now_ns when empty
};

struct WriterStats {
  uint64_t records = 0;  // written to the file (flushed)
  uint64_t chunks = 0;
  uint64_t bytes = 0;  // file size so far
};

// Writes one recording. Not thread-safe: the daemon gives it its own thread behind a
// stream::BoundedQueue (Overflow::kBlock or counted drops, its choice). Every flush writes one
// whole chunk with a single fwrite and fflush, so after a crash of the process the file holds
// every chunk flushed before it, and the reader stops cleanly at a partial last chunk.
class RecordingWriter {
 public:
  // Creates (truncates) `path` and writes the file header. Throws RecordingError naming the path.
  explicit RecordingWriter(const std::string& path, WriterOptions opt = {}, int64_t start_host_t_ns = 0);
  ~RecordingWriter();  // close(); errors are logged, never thrown
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  // Each write may close and flush the current chunk (options). Throw RecordingError on I/O errors.
  void write(const stream::ImuSample& s);
  void write(const stream::CameraFrame& f);
  void write_text(RecordType type, int64_t host_t_ns, std::string_view kind, std::string_view text);
  void write_config(int64_t host_t_ns, std::string_view yaml) {
    write_text(RecordType::kConfig, host_t_ns, "yaml", yaml);
  }
  void write_description(int64_t host_t_ns, std::string_view text) {
    write_text(RecordType::kDescription, host_t_ns, "", text);
  }
  void write_event(int64_t host_t_ns, std::string_view kind, std::string_view text) {
    write_text(RecordType::kEvent, host_t_ns, kind, text);
  }

  // Flushes the open chunk if the flush interval has passed (call when idle, e.g. on a queue timeout).
  void maybe_flush();
  void flush();  // closes the open chunk (if any record is in it) and flushes it to the file
  void close();  // flush, then the footer chunk that marks a clean end; idempotent
  // After an I/O error: closes the file without writing anything more and returns how many records
  // were accepted but never written (the open chunk's). The file keeps the chunks written before the
  // error, and no later retry (close() from the destructor) can append a chunk after a torn one.
  uint64_t abandon();

  const WriterStats& stats() const { return stats_; }
  const std::string& path() const { return path_; }
  bool is_open() const { return static_cast<bool>(file_); }

 private:
  struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  void begin_record(RecordType type, size_t body_bytes);
  void end_record();
  void write_chunk(uint16_t chunk_type, const std::vector<uint8_t>& payload, uint32_t records);
  int64_t now() const;

  std::string path_;
  WriterOptions opt_;
  std::unique_ptr<std::FILE, FileCloser> file_;
  std::vector<uint8_t> payload_;
  uint32_t payload_records_ = 0;
  int64_t last_flush_ns_ = 0;
  int64_t interval_ns_ = 0;
  WriterStats stats_;
};

struct ReaderOptions {
  // false: stop at the first bad chunk (the crash case: everything after a torn chunk is suspect).
  // true: salvage, skipping to the next chunk whose header verifies and reading on.
  bool skip_corrupt_chunks = false;
};

struct ReadReport {
  uint64_t chunks = 0;              // verified chunks read
  uint64_t records = 0;             // records returned
  uint64_t bytes_ok = 0;            // file header + verified chunks
  uint64_t bytes_discarded = 0;     // bytes not read as verified chunks
  uint64_t chunks_discarded = 0;    // bad chunks (a torn tail counts as one), plus intact ones not read after a stop
  uint64_t unknown_records = 0;     // valid framing, type unknown to this version: skipped
  uint64_t bad_records = 0;         // valid framing, invalid contents (e.g. a location out of range): skipped
  uint64_t unknown_chunks = 0;      // verified chunks of an unknown type: skipped
  bool clean_end = false;           // the writer's footer was read
  bool header_damaged = false;      // salvage only: the file header failed its checks; chunks were found by scanning
  uint64_t bytes_after_footer = 0;  // bytes after a footer that is not the file's end (not read)
  std::string stop_reason;          // empty when the file ended cleanly; else what and where (byte offset)
};

// Reads a recording back, verifying every chunk; never crashes or throws on damaged contents
// (those end the read, described in report()). Only failing to open, or a file that is not a
// recording at all (bad magic, unknown major version, too short), throws RecordingError. In salvage
// mode a damaged file header (magic, CRC, truncation) is not fatal while an intact chunk can be found
// after it: one bit flipped in the first 32 bytes must not cost every intact chunk behind them.
class RecordingReader {
 public:
  explicit RecordingReader(const std::string& path, ReaderOptions opt = {});
  ~RecordingReader();
  RecordingReader(const RecordingReader&) = delete;
  RecordingReader& operator=(const RecordingReader&) = delete;

  // The next record in file order; nullopt at the end (clean, truncated or corrupt: see report()).
  std::optional<Record> next();
  std::vector<Record> read_all();

  const ReadReport& report() const { return report_; }
  uint32_t version() const { return version_; }
  int64_t start_host_t_ns() const { return start_host_t_ns_; }
  const std::string& path() const { return path_; }

 private:
  bool read_chunk();  // false at the end
  void salvage_header(const std::string& damage);
  void stop(const std::string& reason, uint64_t at_offset);
  std::optional<uint64_t> find_next_chunk(uint64_t from) const;
  void decode_payload(const std::vector<uint8_t>& payload, uint32_t records);

  struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  std::string path_;
  ReaderOptions opt_;
  std::unique_ptr<std::FILE, FileCloser> file_;
  uint64_t file_size_ = 0;
  uint64_t offset_ = 0;
  uint32_t version_ = 0;
  int64_t start_host_t_ns_ = 0;
  bool done_ = false;
  uint64_t failed_payload_bytes_ = 0;  // payload bytes read whose CRC failed (bounds the salvage scan)
  std::vector<Record> queue_;
  size_t queue_pos_ = 0;
  ReadReport report_;
};

}  // namespace ego4o::replay
