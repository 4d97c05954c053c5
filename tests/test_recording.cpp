// Recording file: round trip, flush cadence, truncation at every offset, CRC-detected corruption (chunks and the
// file header), garbage files.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <vector>

#include "drivers/replay/byte_io.h"
#include "drivers/replay/recording.h"
#include "tests/test_support.h"

using namespace ego4o;
using namespace ego4o::replay;
using stream::ImuSample;

namespace fs = std::filesystem;

namespace {

std::vector<uint8_t> read_bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(f), {});
}

void write_bytes(const fs::path& p, const std::vector<uint8_t>& b, size_t n) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(n));
}

ImuSample sample(uint64_t i) {
  ImuSample s;
  s.location = static_cast<core::ImuLocation>(i % 5);
  s.sensor_id = 1000 + static_cast<uint32_t>(i % 5);
  s.device_t_ns = static_cast<int64_t>(i) * 10'000'000 + 123;
  s.host_t_ns = static_cast<int64_t>(i) * 10'000'000 + 5'000'000'000LL;
  s.seq = i;
  s.acc_mps2 = stream::Vec3(0.1 * i, -9.81, 1e-300 * i);
  s.acc_includes_gravity = i % 3 != 0;
  if (i % 4 != 1) s.q_world_sensor = stream::Quat(0.5, -0.5, 0.5 + 1e-12 * i, -0.5);
  if (i % 2 == 0) s.gyro_radps = stream::Vec3(1.0 / 3.0, -2.0, static_cast<double>(i));
  s.flags = static_cast<uint32_t>(i % 7);
  return s;
}

bool same(const ImuSample& a, const ImuSample& b) {
  return a.location == b.location && a.sensor_id == b.sensor_id && a.device_t_ns == b.device_t_ns &&
         a.host_t_ns == b.host_t_ns && a.seq == b.seq && a.acc_mps2 == b.acc_mps2 &&
         a.acc_includes_gravity == b.acc_includes_gravity && a.flags == b.flags &&
         a.q_world_sensor.has_value() == b.q_world_sensor.has_value() &&
         (!a.q_world_sensor || a.q_world_sensor->coeffs() == b.q_world_sensor->coeffs()) &&
         a.gyro_radps == b.gyro_radps;
}

// A recording of `n` IMU samples flushed every `per_chunk` records, plus a config, a description
// and a camera frame (all three in the first chunk). Returns the chunk boundaries: 32 (the end of
// the file header, where chunk 1 starts), then the file size after each flush while writing.
std::vector<uint64_t> make_recording(const fs::path& p, int n, size_t per_chunk, bool close = true) {
  WriterOptions opt;
  opt.flush_records = per_chunk;
  opt.flush_interval_s = 1e6;
  std::vector<uint64_t> ends;
  RecordingWriter w(p.string(), opt, 42);
  w.write_config(1, "stream:\n  model_rate_hz: 30\n");
  for (int i = 0; i < n; ++i) {
    w.write(sample(i));
    if (i == 3) w.write_description(100, "a person walks forward");
    if (i == 5) {
      stream::CameraFrame f;
      f.camera_id = 2;
      f.device_t_ns = 7;
      f.host_t_ns = 8;
      f.seq = 9;
      f.width = 640;
      f.height = 480;
      f.stride_bytes = 1920;
      f.format = stream::PixelFormat::kRgb8;
      w.write(f);
    }
    if (ends.empty() || w.stats().bytes != ends.back()) ends.push_back(w.stats().bytes);
  }
  if (close) {
    w.close();
  } else {
    w.flush();  // the process "crashes" after its last flush: no footer
    if (w.stats().bytes != ends.back()) ends.push_back(w.stats().bytes);
    // Leak nothing: the writer's destructor would add the footer, so the file is copied first.
    fs::copy_file(p, p.string() + ".crashed", fs::copy_options::overwrite_existing);
  }
  return ends;
}

int count_imu(const std::vector<Record>& recs) {
  int n = 0;
  for (const auto& r : recs) n += std::holds_alternative<ImuSample>(r);
  return n;
}

}  // namespace

TEST_CASE("crc32 and little-endian helpers", "[recording]") {
  const std::string check = "123456789";
  CHECK(crc32(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(check.data()), check.size())) == 0xCBF43926u);
  CHECK(crc32({}) == 0u);
  std::vector<uint8_t> b;
  LeWriter w(b);
  w.u16(0x0102);
  w.u32(0x03040506);
  w.i64(-2);
  w.f64(-1.5);
  w.str("hi");
  CHECK(b[0] == 0x02);
  CHECK(b[1] == 0x01);
  CHECK(b[2] == 0x06);
  CHECK(b[5] == 0x03);
  CHECK(b[6] == 0xfe);
  CHECK(b[13] == 0xff);
  LeReader r(b);
  CHECK(r.u16() == 0x0102);
  CHECK(r.u32() == 0x03040506u);
  CHECK(r.i64() == -2);
  CHECK(r.f64() == -1.5);
  CHECK(r.str(10) == "hi");
  CHECK(r.ok());
  CHECK(r.u32() == 0u);  // past the end: 0 and not ok, never a read out of bounds
  CHECK_FALSE(r.ok());
  LeReader big(b);
  big.skip(22);
  CHECK(big.str(1).empty());  // a length beyond the limit fails
  CHECK_FALSE(big.ok());
}

TEST_CASE("a recording round-trips every record exactly", "[recording]") {
  const auto dir = test::temp_dir("rec_roundtrip");
  const auto p = dir / "a.e4rec";
  make_recording(p, 1000, 64);
  RecordingReader r(p.string());
  CHECK(r.version() == kRecordingVersion);
  CHECK(r.start_host_t_ns() == 42);
  const auto recs = r.read_all();
  REQUIRE(recs.size() == 1000 + 3);
  const auto& rep = r.report();
  CHECK(rep.clean_end);
  CHECK(rep.stop_reason.empty());
  CHECK(rep.bytes_discarded == 0);
  CHECK(rep.chunks_discarded == 0);
  CHECK(rep.records == 1003);
  CHECK(rep.chunks == (1003 + 63) / 64 + 1);  // + the footer
  CHECK(rep.bytes_ok == fs::file_size(p));
  uint64_t i = 0;
  int texts = 0;
  for (const auto& rec : recs) {
    if (auto* s = std::get_if<ImuSample>(&rec)) {
      CHECK(same(*s, sample(i)));
      ++i;
    } else if (auto* t = std::get_if<TextRecord>(&rec)) {
      ++texts;
      if (t->type == RecordType::kConfig) {
        CHECK(t->kind == "yaml");
        CHECK(t->text == "stream:\n  model_rate_hz: 30\n");
      } else {
        CHECK(t->type == RecordType::kDescription);
        CHECK(t->host_t_ns == 100);
        CHECK(t->text == "a person walks forward");
      }
    } else {
      const auto& f = std::get<stream::CameraFrame>(rec);
      CHECK(f.camera_id == 2u);
      CHECK(f.width == 640u);
      CHECK(f.stride_bytes == 1920u);
      CHECK(f.format == stream::PixelFormat::kRgb8);
      CHECK_FALSE(f.pixels);
    }
  }
  CHECK(i == 1000);
  CHECK(texts == 2);
}

TEST_CASE("the writer flushes every N records and every interval, so a crash keeps the flushed data", "[recording]") {
  const auto dir = test::temp_dir("rec_flush");
  int64_t fake_now = 0;
  WriterOptions opt;
  opt.flush_records = 10;
  opt.flush_interval_s = 0.5;
  opt.clock = [&] { return fake_now; };
  RecordingWriter w((dir / "f.e4rec").string(), opt);
  for (int i = 0; i < 25; ++i) w.write(sample(i));
  CHECK(w.stats().records == 20);  // two chunks of 10 are on disk; 5 records wait
  CHECK(w.stats().chunks == 2);
  {
    // Read while the writer is still open, as after a crash: the flushed chunks are all there.
    RecordingReader r((dir / "f.e4rec").string());
    CHECK(count_imu(r.read_all()) == 20);
    CHECK_FALSE(r.report().clean_end);
    CHECK(r.report().stop_reason.find("no footer") != std::string::npos);
    CHECK(r.report().bytes_discarded == 0);
  }
  fake_now = 400'000'000;
  w.maybe_flush();
  CHECK(w.stats().records == 20);
  fake_now = 500'000'000;  // 0.5 s since the last flush
  w.maybe_flush();
  CHECK(w.stats().records == 25);
  fake_now = 1'100'000'000;
  w.write(sample(25));  // a write after the interval flushes too
  CHECK(w.stats().records == 26);
  w.close();
  RecordingReader r((dir / "f.e4rec").string());
  CHECK(count_imu(r.read_all()) == 26);
  CHECK(r.report().clean_end);
  CHECK_THROWS_AS(w.write(sample(0)), RecordingError);  // after close
}

TEST_CASE("the writer never overwrites an existing file", "[recording]") {
  const auto dir = test::temp_dir("rec_no_overwrite");
  const auto p = (dir / "kept.e4rec").string();
  {
    RecordingWriter w(p, WriterOptions{});
    for (int i = 0; i < 5; ++i) w.write(sample(i));
    w.close();
  }
  const auto size = fs::file_size(p);
  CHECK_THROWS_WITH(RecordingWriter(p, WriterOptions{}), Catch::Contains("kept.e4rec: already exists"));
  CHECK(fs::file_size(p) == size);
  RecordingReader r(p);
  CHECK(count_imu(r.read_all()) == 5);
  CHECK(r.report().clean_end);
}

TEST_CASE("a file cut at any byte of its last chunk replays up to the last whole chunk", "[recording]") {
  const auto dir = test::temp_dir("rec_trunc");
  const auto p = dir / "t.e4rec";
  const auto ends = make_recording(p, 297, 50, false);  // 300 records: 6 chunks of 50
  const auto bytes = read_bytes(p.string() + ".crashed");
  REQUIRE(ends.size() >= 3);
  const uint64_t last_start = ends[ends.size() - 2];  // where the last chunk begins
  REQUIRE(bytes.size() == ends.back());
  RecordingReader full((dir / "t.e4rec.crashed").string());
  CHECK(count_imu(full.read_all()) == 297);
  CHECK(full.report().bytes_discarded == 0);
  const auto cut_path = dir / "cut.e4rec";
  // The samples in the whole chunks before the last one.
  write_bytes(cut_path, bytes, last_start);
  RecordingReader before(cut_path.string());
  const int n_before = count_imu(before.read_all());
  CHECK(n_before == 247);  // the last chunk holds 50 samples
  // Every cut offset, from the end down: shrinking one copy in place (rewriting ~35 KB 6000 times
  // would take seconds on a slow temporary file system).
  write_bytes(cut_path, bytes, bytes.size());
  int cuts = 0;
  for (uint64_t cut = bytes.size() - 1; cut >= last_start; --cut) {
    fs::resize_file(cut_path, cut);
    RecordingReader r(cut_path.string());
    const auto recs = r.read_all();
    const auto& rep = r.report();
    INFO("cut at " << cut << ": " << rep.stop_reason);
    REQUIRE(count_imu(recs) == n_before);  // the last chunk is lost, nothing else
    CHECK_FALSE(rep.clean_end);
    CHECK(rep.bytes_ok == last_start);
    CHECK(rep.bytes_discarded == cut - last_start);
    CHECK(rep.chunks_discarded == (cut > last_start ? 1u : 0u));
    if (cut > last_start) CHECK(rep.stop_reason.find("truncated") != std::string::npos);
    ++cuts;
  }
  CHECK(cuts > 5000);
  // Cuts inside earlier chunks: everything before the cut chunk survives.
  std::mt19937 rng(3);
  std::uniform_int_distribution<uint64_t> off(32, last_start - 1);
  std::vector<uint64_t> earlier(200);
  for (auto& x : earlier) x = off(rng);
  std::sort(earlier.rbegin(), earlier.rend());
  for (const uint64_t cut : earlier) {
    fs::resize_file(cut_path, cut);
    RecordingReader r(cut_path.string());
    const int n = count_imu(r.read_all());
    const uint64_t whole = *std::prev(std::upper_bound(ends.begin(), ends.end(), cut));  // last boundary <= cut
    CHECK(r.report().bytes_ok == whole);
    CHECK(r.report().bytes_discarded == cut - whole);
    CHECK(n < n_before);
  }
}

TEST_CASE("corrupted bytes are caught by the CRC; salvage mode skips the bad chunk", "[recording]") {
  const auto dir = test::temp_dir("rec_corrupt");
  const auto p = dir / "c.e4rec";
  // 503 records in chunks of 100: chunks 1-5 full (chunk 1 has the 3 non-IMU records), chunk 6 has
  // 3 samples, then the footer: 7 chunks. ends[j] is where chunk j + 1 starts.
  const auto ends = make_recording(p, 500, 100);
  const auto bytes = read_bytes(p);
  RecordingReader clean(p.string());
  CHECK(count_imu(clean.read_all()) == 500);
  const uint64_t total_chunks = clean.report().chunks;
  CHECK(total_chunks == 7);
  const auto bad_path = dir / "bad.e4rec";
  const uint64_t third = ends[2], fourth = ends[3];
  std::mt19937 rng(4);
  for (int trial = 0; trial < 60; ++trial) {
    auto b = bytes;
    // Any byte of the third chunk, its header included.
    std::uniform_int_distribution<uint64_t> pos(third, fourth - 1);
    const uint64_t at = pos(rng);
    b[at] ^= static_cast<uint8_t>(1u << (trial % 8));
    write_bytes(bad_path, b, b.size());
    {
      RecordingReader r(bad_path.string());
      const int n = count_imu(r.read_all());
      const auto& rep = r.report();
      INFO("flipped byte " << at << ": " << rep.stop_reason);
      CHECK(n == 197);  // chunks 1 and 2
      CHECK_FALSE(rep.clean_end);
      CHECK(rep.bytes_ok == third);
      CHECK(rep.bytes_discarded == b.size() - third);
      CHECK(rep.chunks_discarded == total_chunks - 2);  // the bad one and every chunk after it
      CHECK((rep.stop_reason.find("CRC") != std::string::npos || rep.stop_reason.find("magic") != std::string::npos ||
             rep.stop_reason.find("limit") != std::string::npos));
    }
    {
      ReaderOptions salvage;
      salvage.skip_corrupt_chunks = true;
      RecordingReader r(bad_path.string(), salvage);
      const int n = count_imu(r.read_all());
      CHECK(n == 400);  // only the damaged chunk's 100 samples are lost
      CHECK(r.report().clean_end);
      CHECK(r.report().chunks_discarded == 1);
      CHECK(r.report().bytes_discarded == fourth - third);
    }
  }
}

TEST_CASE("salvage mode reads every chunk behind a damaged file header; stop mode refuses the file", "[recording]") {
  const auto dir = test::temp_dir("rec_bad_header");
  const auto p = dir / "c.e4rec";
  make_recording(p, 500, 100);
  const auto bytes = read_bytes(p);
  const auto bad_path = dir / "bad.e4rec";
  ReaderOptions salvage;
  salvage.skip_corrupt_chunks = true;
  // Every bit of the 32-byte header, one at a time: magic, version, size, start time, flags and the CRC itself.
  for (size_t bit = 0; bit < 32 * 8; ++bit) {
    auto b = bytes;
    b[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
    write_bytes(bad_path, b, b.size());
    INFO("flipped bit " << bit);
    CHECK_THROWS_AS(RecordingReader(bad_path.string()), RecordingError);
    RecordingReader r(bad_path.string(), salvage);
    const auto recs = r.read_all();
    const auto& rep = r.report();
    CHECK(count_imu(recs) == 500);
    CHECK(rep.header_damaged);
    CHECK(rep.clean_end);
    CHECK(rep.chunks == 7);
    CHECK(rep.bytes_discarded == 32);
    CHECK(rep.bytes_ok + rep.bytes_discarded == b.size());
    CHECK(r.version() == 1);
    CHECK(r.start_host_t_ns() == 0);  // unknown, not whatever the damaged field held
    CHECK_THAT(rep.stop_reason, Catch::Contains("damaged file header") && Catch::Contains("chunks from byte 32"));
  }
  // A header torn off entirely (the first 20 bytes gone): still found by the scan.
  {
    std::vector<uint8_t> b(bytes.begin() + 20, bytes.end());
    write_bytes(bad_path, b, b.size());
    CHECK_THROWS_WITH(RecordingReader(bad_path.string()), Catch::Contains("not an ego4o recording"));
    RecordingReader r(bad_path.string(), salvage);
    CHECK(count_imu(r.read_all()) == 500);
    CHECK(r.report().bytes_discarded == 12);
  }
  // Salvage finds nothing in a file with no intact chunk and says so, naming the file.
  std::vector<uint8_t> junk(4096);
  std::mt19937 rng(9);
  for (auto& c : junk) c = static_cast<uint8_t>(rng());
  write_bytes(bad_path, junk, junk.size());
  CHECK_THROWS_WITH(RecordingReader(bad_path.string(), salvage),
                    Catch::Contains(bad_path.string()) && Catch::Contains("salvage found no intact chunk"));
  // A header whose CRC holds is what the writer wrote: an unknown version is refused in salvage mode too.
  auto v2 = bytes;
  v2[8] = 2;
  const uint32_t crc = crc32(std::span<const uint8_t>(v2).first(28));
  for (int k = 0; k < 4; ++k) v2[28 + k] = static_cast<uint8_t>(crc >> (8 * k));
  write_bytes(bad_path, v2, v2.size());
  CHECK_THROWS_WITH(RecordingReader(bad_path.string(), salvage), Catch::Contains("recording version 2"));
}

TEST_CASE("salvage gives up on overlapping chunk headers that verify while their payloads do not, in bounded time",
          "[recording]") {
  // A crafted file: the recording's own file header, then 400 chunk headers 24 bytes apart, each with a valid
  // header CRC, a 1 MiB payload and a wrong payload CRC. Salvage re-scans from one byte past each failure, so
  // without a bound it would check 400 MiB of payloads (64 MiB headers: hours for a file of 70 MB).
  const auto dir = test::temp_dir("rec_overlap");
  const auto good = dir / "good.e4rec";
  make_recording(good, 10, 10);
  auto bytes = read_bytes(good);
  bytes.resize(32);
  constexpr uint32_t kPayload = 1u << 20;
  for (int k = 0; k < 400; ++k) {
    std::vector<uint8_t> h;
    auto put32 = [&](uint32_t v) {
      for (int b = 0; b < 4; ++b) h.push_back(static_cast<uint8_t>(v >> (8 * b)));
    };
    put32(0x4B433445u);  // "E4CK"
    put32(1);            // records chunk, no flags
    put32(kPayload);
    put32(1);
    put32(0xDEADBEEFu);
    put32(crc32(std::span<const uint8_t>(h)));
    bytes.insert(bytes.end(), h.begin(), h.end());
  }
  bytes.resize(bytes.size() + kPayload, 0);
  const auto p = dir / "overlap.e4rec";
  write_bytes(p, bytes, bytes.size());
  RecordingReader r(p.string(), ReaderOptions{true});
  CHECK(r.read_all().empty());
  const auto& rep = r.report();
  CHECK_THAT(rep.stop_reason, Catch::Contains("chunk payload CRC mismatch at byte 32") &&
                                  Catch::Contains("salvage gave up") && Catch::Contains("more than twice the file"));
  CHECK(rep.chunks_discarded < 100);  // twice the 1.1 MB file + 64 MiB of 1 MiB payloads, not all 400
  CHECK(rep.bytes_ok + rep.bytes_discarded == bytes.size());
  CHECK(!rep.clean_end);
}

TEST_CASE("garbage and foreign files give clear errors or a clean stop, never a crash", "[recording]") {
  const auto dir = test::temp_dir("rec_garbage");
  const auto p = dir / "g.bin";
  CHECK_THROWS_WITH(RecordingReader((dir / "missing.e4rec").string()), Catch::Contains("cannot open"));
  write_bytes(p, {}, 0);
  CHECK_THROWS_WITH(RecordingReader(p.string()), Catch::Contains("not an ego4o recording"));
  std::vector<uint8_t> junk(5000);
  std::mt19937 rng(5);
  for (auto& c : junk) c = static_cast<uint8_t>(rng());
  write_bytes(p, junk, junk.size());
  CHECK_THROWS_WITH(RecordingReader(p.string()), Catch::Contains("not an ego4o recording"));
  // A valid header then garbage: opens, yields nothing, says why.
  const auto good = dir / "good.e4rec";
  make_recording(good, 100, 10);
  auto bytes = read_bytes(good);
  write_bytes(p, bytes, 20);
  CHECK_THROWS_WITH(RecordingReader(p.string()), Catch::Contains("truncated file header"));
  auto h = bytes;
  h[9] ^= 0xff;  // version field: the header CRC catches it first
  write_bytes(p, h, h.size());
  CHECK_THROWS_WITH(RecordingReader(p.string()), Catch::Contains("corrupt"));
  std::vector<uint8_t> mixed(bytes.begin(), bytes.begin() + 32);
  mixed.insert(mixed.end(), junk.begin(), junk.end());
  write_bytes(p, mixed, mixed.size());
  {
    RecordingReader r(p.string());
    CHECK(r.read_all().empty());
    CHECK(r.report().stop_reason.find("no chunk magic") != std::string::npos);
    CHECK(r.report().bytes_discarded == junk.size());
  }
  // Random damage anywhere, many times: every read ends cleanly with a consistent report.
  for (int trial = 0; trial < 300; ++trial) {
    auto b = bytes;
    const int flips = 1 + trial % 20;
    for (int f = 0; f < flips; ++f) b[32 + rng() % (b.size() - 32)] = static_cast<uint8_t>(rng());
    if (trial % 4 == 3) b[rng() % 32] ^= 0x10;  // a salvage trial with a damaged file header too
    const size_t len = 32 + rng() % (b.size() - 31);
    write_bytes(p, b, len);
    ReaderOptions opt;
    opt.skip_corrupt_chunks = trial % 2;
    std::unique_ptr<RecordingReader> opened;
    try {
      opened = std::make_unique<RecordingReader>(p.string(), opt);
    } catch (const RecordingError& e) {
      INFO(e.what());
      CHECK(trial % 4 == 3);  // only a damaged header with no intact chunk left refuses to open
      continue;
    }
    RecordingReader& r = *opened;
    const auto recs = r.read_all();
    const auto& rep = r.report();
    CHECK(rep.bytes_ok + rep.bytes_discarded == len);
    CHECK(recs.size() == rep.records);
  }
}
