// Recording writer and reader: file header, CRC-checked chunks, little-endian records (docs/RECORDING.md).
#include "drivers/replay/recording.h"

#include <spdlog/spdlog.h>
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <span>

#include "drivers/replay/byte_io.h"
#include "pipeline/core/clock.h"

namespace ego4o::replay {

using stream::Quat;
using stream::Vec3;

namespace {

// File header: magic, u32 version, u32 header size, i64 start time, u32 flags, u32 CRC of the rest.
constexpr std::array<uint8_t, 8> kFileMagic = {'E', 'G', 'O', '4', 'O', 'R', 'E', 'C'};
constexpr size_t kFileHeaderBytes = 32;
// Chunk header: u32 magic "E4CK", u16 type, u16 flags, u32 payload bytes, u32 records,
// u32 payload CRC, u32 CRC of the header's first 20 bytes (so a garbage length is never trusted).
constexpr uint32_t kChunkMagic = 0x4B433445u;  // bytes 'E' '4' 'C' 'K'
constexpr size_t kChunkHeaderBytes = 24;
constexpr uint32_t kMaxChunkPayload = 64u << 20;
constexpr uint16_t kChunkRecords = 1;
constexpr uint16_t kChunkFooter = 2;
// Record header: u16 type, u32 body bytes. Bodies may grow in later versions (fields appended);
// readers take the fields they know and skip the rest.
constexpr size_t kRecordHeaderBytes = 6;
constexpr size_t kImuBodyBytes = 116;
constexpr size_t kCameraBodyBytes = 48;
constexpr size_t kMaxKindBytes = 256;
constexpr size_t kMaxTextBytes = 16u << 20;

enum ImuBits : uint8_t { kBitGravity = 1, kBitQuat = 2, kBitGyro = 4 };

std::string errno_text() { return std::strerror(errno); }

struct ChunkHeader {
  uint16_t type = 0;
  uint16_t flags = 0;
  uint32_t payload_bytes = 0;
  uint32_t records = 0;
  uint32_t payload_crc = 0;
};

// Decodes a chunk header; nullopt unless magic and header CRC match.
std::optional<ChunkHeader> parse_chunk_header(std::span<const uint8_t> b) {
  if (b.size() < kChunkHeaderBytes) return std::nullopt;
  LeReader r(b.first(kChunkHeaderBytes));
  if (r.u32() != kChunkMagic) return std::nullopt;
  ChunkHeader h;
  h.type = r.u16();
  h.flags = r.u16();
  h.payload_bytes = r.u32();
  h.records = r.u32();
  h.payload_crc = r.u32();
  const uint32_t header_crc = r.u32();
  if (!r.ok() || header_crc != crc32(b.first(20))) return std::nullopt;
  return h;
}

}  // namespace

// ---------------------------------------------------------------- writer

RecordingWriter::RecordingWriter(const std::string& path, WriterOptions opt, int64_t start_host_t_ns)
    : path_(path), opt_(std::move(opt)) {
  if (!(opt_.flush_interval_s > 0.0)) throw RecordingError(path_ + ": flush_interval_s must be > 0");
  if (opt_.flush_records == 0) throw RecordingError(path_ + ": flush_records must be > 0");
  if (opt_.max_chunk_bytes == 0 || opt_.max_chunk_bytes > kMaxChunkPayload / 2) {
    throw RecordingError(path_ + ": max_chunk_bytes must be in (0, 32 MiB]");
  }
  interval_ns_ = core::s_to_ns(opt_.flush_interval_s);
  // Create-only ("x"): a recording is never overwritten, whether by a name chosen twice in one second,
  // a control request naming an old recording, or a replay recording onto its own input.
  file_.reset(std::fopen(path_.c_str(), "wbx"));
  if (!file_) {
    if (errno == EEXIST) throw RecordingError(path_ + ": already exists; recordings are never overwritten");
    throw RecordingError(path_ + ": cannot create the recording: " + errno_text());
  }
  if (start_host_t_ns == 0) start_host_t_ns = now();
  std::vector<uint8_t> h;
  LeWriter w(h);
  w.bytes(kFileMagic);
  w.u32(kRecordingVersion);
  w.u32(kFileHeaderBytes);
  w.i64(start_host_t_ns);
  w.u32(0);  // flags
  w.u32(crc32(h));
  if (std::fwrite(h.data(), 1, h.size(), file_.get()) != h.size() || std::fflush(file_.get()) != 0) {
    throw RecordingError(path_ + ": cannot write the file header: " + errno_text());
  }
  stats_.bytes = h.size();
  last_flush_ns_ = now();
  payload_.reserve(std::min<size_t>(opt_.max_chunk_bytes + 4096, 1 << 20));
}

RecordingWriter::~RecordingWriter() {
  try {
    close();
  } catch (const std::exception& e) {
    spdlog::error("recording {}: {}", path_, e.what());
  }
}

int64_t RecordingWriter::now() const { return opt_.clock ? opt_.clock() : core::now_ns(); }

void RecordingWriter::begin_record(RecordType type, size_t body_bytes) {
  if (!file_) throw RecordingError(path_ + ": write after close");
  LeWriter w(payload_);
  w.u16(static_cast<uint16_t>(type));
  w.u32(static_cast<uint32_t>(body_bytes));
}

void RecordingWriter::end_record() {
  ++payload_records_;
  if (payload_records_ >= opt_.flush_records || payload_.size() >= opt_.max_chunk_bytes) {
    flush();
  } else {
    maybe_flush();
  }
}

void RecordingWriter::write(const stream::ImuSample& s) {
  begin_record(RecordType::kImuSample, kImuBodyBytes);
  LeWriter w(payload_);
  uint8_t bits = 0;
  if (s.acc_includes_gravity) bits |= kBitGravity;
  if (s.q_world_sensor) bits |= kBitQuat;
  if (s.gyro_radps) bits |= kBitGyro;
  w.u8(static_cast<uint8_t>(core::index_of(s.location)));
  w.u8(bits);
  w.u16(0);
  w.u32(s.sensor_id);
  w.i64(s.device_t_ns);
  w.i64(s.host_t_ns);
  w.u64(s.seq);
  w.u32(s.flags);
  for (int i = 0; i < 3; ++i) w.f64(s.acc_mps2(i));
  const Quat q = s.q_world_sensor.value_or(Quat(0, 0, 0, 0));
  w.f64(q.w());
  w.f64(q.x());
  w.f64(q.y());
  w.f64(q.z());
  const Vec3 g = s.gyro_radps.value_or(Vec3::Zero());
  for (int i = 0; i < 3; ++i) w.f64(g(i));
  end_record();
}

void RecordingWriter::write(const stream::CameraFrame& f) {
  begin_record(RecordType::kCameraFrame, kCameraBodyBytes);
  LeWriter w(payload_);
  w.u32(f.camera_id);
  w.i64(f.device_t_ns);
  w.i64(f.host_t_ns);
  w.u64(f.seq);
  w.u32(f.width);
  w.u32(f.height);
  w.u32(f.stride_bytes);
  w.u32(static_cast<uint32_t>(f.format));
  w.u32(f.flags);
  end_record();
}

void RecordingWriter::write_text(RecordType type, int64_t host_t_ns, std::string_view kind, std::string_view text) {
  if (kind.size() > kMaxKindBytes) throw RecordingError(path_ + ": record kind longer than 256 bytes");
  if (text.size() > kMaxTextBytes) throw RecordingError(path_ + ": text record longer than 16 MiB");
  begin_record(type, 8 + 4 + kind.size() + 4 + text.size());
  LeWriter w(payload_);
  w.i64(host_t_ns);
  w.str(kind);
  w.str(text);
  end_record();
}

void RecordingWriter::maybe_flush() {
  if (file_ && now() - last_flush_ns_ >= interval_ns_) flush();
}

void RecordingWriter::write_chunk(uint16_t chunk_type, const std::vector<uint8_t>& payload, uint32_t records) {
  std::vector<uint8_t> h;
  LeWriter w(h);
  w.u32(kChunkMagic);
  w.u16(chunk_type);
  w.u16(0);
  w.u32(static_cast<uint32_t>(payload.size()));
  w.u32(records);
  w.u32(crc32(payload));
  w.u32(crc32(h));
  std::FILE* f = file_.get();
  if (std::fwrite(h.data(), 1, h.size(), f) != h.size() ||
      std::fwrite(payload.data(), 1, payload.size(), f) != payload.size() || std::fflush(f) != 0) {
    throw RecordingError(path_ + ": write failed: " + errno_text());
  }
  if (opt_.sync && ::fdatasync(::fileno(f)) != 0) throw RecordingError(path_ + ": fdatasync failed: " + errno_text());
  stats_.bytes += h.size() + payload.size();
  ++stats_.chunks;
}

void RecordingWriter::flush() {
  if (!file_) return;
  last_flush_ns_ = now();
  if (payload_records_ == 0) return;
  write_chunk(kChunkRecords, payload_, payload_records_);
  stats_.records += payload_records_;
  payload_.clear();
  payload_records_ = 0;
}

void RecordingWriter::close() {
  if (!file_) return;
  flush();
  std::vector<uint8_t> footer;
  LeWriter w(footer);
  w.u64(stats_.records);
  w.u64(stats_.chunks);
  write_chunk(kChunkFooter, footer, 0);
  std::FILE* f = file_.release();
  if (std::fclose(f) != 0) throw RecordingError(path_ + ": close failed: " + errno_text());
}

uint64_t RecordingWriter::abandon() {
  const uint64_t lost = payload_records_;
  payload_.clear();
  payload_records_ = 0;
  file_.reset();
  return lost;
}

// ---------------------------------------------------------------- reader

RecordingReader::RecordingReader(const std::string& path, ReaderOptions opt) : path_(path), opt_(opt) {
  file_.reset(std::fopen(path_.c_str(), "rb"));
  if (!file_) throw RecordingError(path_ + ": cannot open: " + errno_text());
  if (::fseeko(file_.get(), 0, SEEK_END) != 0) throw RecordingError(path_ + ": cannot seek: " + errno_text());
  file_size_ = static_cast<uint64_t>(::ftello(file_.get()));
  std::rewind(file_.get());
  std::array<uint8_t, kFileHeaderBytes> h{};
  const size_t got = std::fread(h.data(), 1, h.size(), file_.get());
  std::string damage;  // why the file header cannot be trusted; empty when it can
  uint32_t header_bytes = 0;
  if (got < kFileMagic.size() || !std::equal(kFileMagic.begin(), kFileMagic.end(), h.begin())) {
    damage = "not an ego4o recording (no EGO4OREC magic at the start; " + std::to_string(file_size_) + " bytes)";
  } else if (got < kFileHeaderBytes) {
    damage = "truncated file header (" + std::to_string(got) + " of " + std::to_string(kFileHeaderBytes) + " bytes)";
  } else {
    LeReader r(h);
    r.skip(kFileMagic.size());
    version_ = r.u32();
    header_bytes = r.u32();
    start_host_t_ns_ = r.i64();
    r.u32();  // flags
    if (r.u32() != crc32(std::span<const uint8_t>(h).first(28))) damage = "the file header is corrupt (CRC mismatch)";
  }
  if (!damage.empty()) {
    if (!opt_.skip_corrupt_chunks) throw RecordingError(path_ + ": " + damage);
    salvage_header(damage);
    return;
  }
  // The CRC held, so these fields are what the writer wrote: a version or size we cannot read is not damage.
  if (version_ != kRecordingVersion) {
    throw RecordingError(path_ + ": recording version " + std::to_string(version_) + ", this build reads " +
                         std::to_string(kRecordingVersion));
  }
  if (header_bytes < kFileHeaderBytes || header_bytes > file_size_) {
    throw RecordingError(path_ + ": bad file header size " + std::to_string(header_bytes));
  }
  offset_ = header_bytes;
  report_.bytes_ok = header_bytes;
}

void RecordingReader::salvage_header(const std::string& damage) {
  // Only version 1 exists, so its layout is assumed. The scan starts at byte 0, not 32: a chunk header
  // must pass its own CRC, which no byte of a file header or of foreign data does by chance.
  const auto first = find_next_chunk(0);
  if (!first) throw RecordingError(path_ + ": " + damage + "; salvage found no intact chunk after it");
  version_ = kRecordingVersion;
  start_host_t_ns_ = 0;  // unknown: the field may be the damaged one
  report_.header_damaged = true;
  report_.stop_reason = "damaged file header: " + damage + "; chunks from byte " + std::to_string(*first);
  report_.bytes_discarded = *first;
  offset_ = *first;
}

RecordingReader::~RecordingReader() = default;

std::optional<uint64_t> RecordingReader::find_next_chunk(uint64_t from) const {
  constexpr size_t kBlock = 1 << 20;
  std::vector<uint8_t> buf;
  for (uint64_t pos = from; pos + kChunkHeaderBytes <= file_size_;) {
    const size_t want = static_cast<size_t>(std::min<uint64_t>(kBlock + kChunkHeaderBytes, file_size_ - pos));
    buf.resize(want);
    if (::fseeko(file_.get(), static_cast<off_t>(pos), SEEK_SET) != 0) return std::nullopt;
    if (std::fread(buf.data(), 1, want, file_.get()) != want) return std::nullopt;
    for (size_t i = 0; i + kChunkHeaderBytes <= want; ++i) {
      if (buf[i] != 'E' || buf[i + 1] != '4') continue;
      if (parse_chunk_header(std::span<const uint8_t>(buf).subspan(i))) return pos + i;
    }
    pos += want - kChunkHeaderBytes + 1;  // headers across the block edge are seen in the next block
  }
  return std::nullopt;
}

void RecordingReader::stop(const std::string& reason, uint64_t at) {
  if (report_.stop_reason.empty()) report_.stop_reason = reason + " at byte " + std::to_string(at);
  ++report_.chunks_discarded;
  if (opt_.skip_corrupt_chunks) {
    // Salvage re-scans from one byte past each bad chunk, so chunk headers that verify but claim long payloads
    // that do not (only a crafted file has them: a random header passes its CRC once in 2^32) would each cost
    // a read of up to 64 MiB, 24 bytes apart: hours for a file of 70 MB. Real damage never checks more than
    // about the file's size of failed payloads; past twice that the salvage ends, saying why.
    if (failed_payload_bytes_ > 2 * file_size_ + kMaxChunkPayload) {
      report_.bytes_discarded += file_size_ - at;
      report_.stop_reason += "; salvage gave up at byte " + std::to_string(at) + ": " +
                             std::to_string(failed_payload_bytes_) +
                             " bytes of chunk payloads failed their CRC, more than twice the file (chunk headers "
                             "that verify but whose payloads do not, overlapping)";
      done_ = true;
      return;
    }
    if (auto next = find_next_chunk(at + 1)) {
      report_.bytes_discarded += *next - at;
      offset_ = *next;
      return;
    }
    report_.bytes_discarded += file_size_ - at;
    done_ = true;
    return;
  }
  // Stopping: count what is given up, hopping over the intact-looking chunks after the damage.
  report_.bytes_discarded += file_size_ - at;
  uint64_t pos = at + 1;
  while (auto next = find_next_chunk(pos)) {
    ++report_.chunks_discarded;
    std::array<uint8_t, kChunkHeaderBytes> hb{};
    ::fseeko(file_.get(), static_cast<off_t>(*next), SEEK_SET);
    if (std::fread(hb.data(), 1, hb.size(), file_.get()) != hb.size()) break;
    const auto h = parse_chunk_header(hb);
    pos = *next + kChunkHeaderBytes + (h ? h->payload_bytes : 0);
  }
  done_ = true;
}

bool RecordingReader::read_chunk() {
  while (!done_) {
    if (offset_ >= file_size_) {
      if (!report_.clean_end && report_.stop_reason.empty()) {
        report_.stop_reason = "no footer: the writer did not close the file (a crash, or still recording)";
      }
      done_ = true;
      return false;
    }
    const uint64_t at = offset_;
    const uint64_t remaining = file_size_ - at;
    if (remaining < kChunkHeaderBytes) {
      stop("truncated chunk header (" + std::to_string(remaining) + " of 24 bytes)", at);
      continue;
    }
    std::array<uint8_t, kChunkHeaderBytes> hb{};
    if (::fseeko(file_.get(), static_cast<off_t>(at), SEEK_SET) != 0 ||
        std::fread(hb.data(), 1, hb.size(), file_.get()) != hb.size()) {
      stop("read error: " + errno_text(), at);
      continue;
    }
    const auto h = parse_chunk_header(hb);
    if (!h) {
      LeReader r(hb);
      stop(r.u32() == kChunkMagic ? "chunk header CRC mismatch" : "no chunk magic", at);
      continue;
    }
    if (h->payload_bytes > kMaxChunkPayload) {
      stop("chunk payload of " + std::to_string(h->payload_bytes) + " bytes exceeds the 64 MiB limit", at);
      continue;
    }
    if (remaining - kChunkHeaderBytes < h->payload_bytes) {
      stop("truncated chunk (" + std::to_string(remaining - kChunkHeaderBytes) + " of " +
               std::to_string(h->payload_bytes) + " payload bytes)",
           at);
      continue;
    }
    std::vector<uint8_t> payload(h->payload_bytes);
    if (std::fread(payload.data(), 1, payload.size(), file_.get()) != payload.size()) {
      stop("read error: " + errno_text(), at);
      continue;
    }
    if (crc32(payload) != h->payload_crc) {
      failed_payload_bytes_ += payload.size();
      stop("chunk payload CRC mismatch", at);
      continue;
    }
    offset_ = at + kChunkHeaderBytes + h->payload_bytes;
    ++report_.chunks;
    report_.bytes_ok += kChunkHeaderBytes + h->payload_bytes;
    if (h->type == kChunkRecords) {
      decode_payload(payload, h->records);
      if (queue_pos_ < queue_.size()) return true;
    } else if (h->type == kChunkFooter) {
      report_.clean_end = true;
      if (offset_ < file_size_) {
        // Not read (two files concatenated, say): counted as one discarded region, as a torn tail is.
        report_.bytes_after_footer = file_size_ - offset_;
        report_.bytes_discarded += file_size_ - offset_;
        ++report_.chunks_discarded;
        const std::string what =
            std::to_string(file_size_ - offset_) + " bytes after the footer at byte " + std::to_string(offset_);
        report_.stop_reason = report_.stop_reason.empty() ? what : report_.stop_reason + "; " + what;
      }
      done_ = true;
      return false;
    } else {
      ++report_.unknown_chunks;
    }
  }
  return false;
}

void RecordingReader::decode_payload(const std::vector<uint8_t>& payload, uint32_t records) {
  queue_.clear();
  queue_pos_ = 0;
  LeReader r(payload);
  for (uint32_t i = 0; i < records; ++i) {
    const uint16_t type = r.u16();
    const uint32_t len = r.u32();
    auto body = r.take(len);
    if (!r.ok()) {  // the chunk's CRC held, so this is a writer bug: keep what decoded
      ++report_.bad_records;
      return;
    }
    LeReader b(body);
    switch (static_cast<RecordType>(type)) {
      case RecordType::kImuSample: {
        stream::ImuSample s;
        const uint8_t loc = b.u8();
        const uint8_t bits = b.u8();
        b.u16();
        s.sensor_id = b.u32();
        s.device_t_ns = b.i64();
        s.host_t_ns = b.i64();
        s.seq = b.u64();
        s.flags = b.u32();
        for (int k = 0; k < 3; ++k) s.acc_mps2(k) = b.f64();
        const double qw = b.f64(), qx = b.f64(), qy = b.f64(), qz = b.f64();
        Vec3 g;
        for (int k = 0; k < 3; ++k) g(k) = b.f64();
        if (!b.ok() || loc >= core::kNumImuLocations) {
          ++report_.bad_records;
          break;
        }
        s.location = static_cast<core::ImuLocation>(loc);
        s.acc_includes_gravity = bits & kBitGravity;
        if (bits & kBitQuat) s.q_world_sensor = Quat(qw, qx, qy, qz);
        if (bits & kBitGyro) s.gyro_radps = g;
        queue_.emplace_back(std::move(s));
        break;
      }
      case RecordType::kCameraFrame: {
        stream::CameraFrame f;
        f.camera_id = b.u32();
        f.device_t_ns = b.i64();
        f.host_t_ns = b.i64();
        f.seq = b.u64();
        f.width = b.u32();
        f.height = b.u32();
        f.stride_bytes = b.u32();
        f.format = static_cast<stream::PixelFormat>(b.u32());
        f.flags = b.u32();
        if (!b.ok()) {
          ++report_.bad_records;
          break;
        }
        queue_.emplace_back(std::move(f));
        break;
      }
      case RecordType::kConfig:
      case RecordType::kDescription:
      case RecordType::kEvent: {
        TextRecord t;
        t.type = static_cast<RecordType>(type);
        t.host_t_ns = b.i64();
        t.kind = b.str(kMaxKindBytes);
        t.text = b.str(kMaxTextBytes);
        if (!b.ok()) {
          ++report_.bad_records;
          break;
        }
        queue_.emplace_back(std::move(t));
        break;
      }
      default:
        ++report_.unknown_records;
        break;
    }
  }
}

std::optional<Record> RecordingReader::next() {
  while (queue_pos_ >= queue_.size()) {
    if (done_ || !read_chunk()) return std::nullopt;
  }
  ++report_.records;
  return std::move(queue_[queue_pos_++]);
}

std::vector<Record> RecordingReader::read_all() {
  std::vector<Record> out;
  while (auto r = next()) out.push_back(std::move(*r));
  return out;
}

}  // namespace ego4o::replay
