// .npy writing and reading round trip, and clear errors for bad files.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "pipeline/core/npy.h"

using namespace ego4o::core;

namespace {

// A version-1 .npy with the given shape text and `data_bytes` zero bytes of data, whatever the shape says.
std::string write_raw(const std::filesystem::path& path, const std::string& shape, size_t data_bytes) {
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + shape + "), }\n";
  std::ofstream out(path, std::ios::binary);
  out.write("\x93NUMPY\x01\x00", 8);
  const char len[2] = {static_cast<char>(header.size() & 0xff), static_cast<char>(header.size() >> 8)};
  out.write(len, 2);
  out << header << std::string(data_bytes, '\0');
  return path.string();
}

}  // namespace

TEST_CASE("npy round trip", "[npy]") {
  const auto dir = std::filesystem::temp_directory_path() / "ego4o_test_npy";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "a.npy").string();
  std::vector<float> v = {1.5f, -2.0f, 3.25f, 0.f, 7.f, 8.f};
  write_npy_f32(path, {2, 3}, v);
  const auto a = read_npy(path);
  REQUIRE(a.shape == std::vector<int64_t>{2, 3});
  for (size_t i = 0; i < v.size(); ++i) CHECK(a.data[i] == v[i]);
  std::ofstream(dir / "bad.npy") << "not numpy";
  CHECK_THROWS_WITH(read_npy((dir / "bad.npy").string()), Catch::Contains("bad.npy"));
  CHECK_THROWS_WITH(read_npy((dir / "missing.npy").string()), Catch::Contains("cannot open"));
}

TEST_CASE("an npy shape that disagrees with the file's data is refused before any allocation, naming the file",
          "[npy]") {
  const auto dir = std::filesystem::temp_directory_path() / "ego4o_test_npy";
  std::filesystem::create_directories(dir);
  CHECK(read_npy(write_raw(dir / "ok.npy", "2, 3", 24)).size() == 6);
  // A trillion floats claimed, 24 bytes present: refused without reserving 4 TB.
  CHECK_THROWS_WITH(read_npy(write_raw(dir / "huge.npy", "1000000000000,", 24)),
                    Catch::Contains("huge.npy") && Catch::Contains("needs 4000000000000 data bytes, the file has 24"));
  CHECK_THROWS_WITH(read_npy(write_raw(dir / "short.npy", "2, 3", 20)), Catch::Contains("the file has 20"));
  CHECK_THROWS_WITH(read_npy(write_raw(dir / "long.npy", "2, 3", 28)), Catch::Contains("the file has 28"));
  CHECK_THROWS_WITH(read_npy(write_raw(dir / "overflow.npy", "4294967296, 4294967296", 24)),
                    Catch::Contains("overflow.npy") && Catch::Contains("too large"));
  CHECK_THROWS_WITH(read_npy(write_raw(dir / "digits.npy", "99999999999999999999,", 24)),
                    Catch::Contains("digits.npy") && Catch::Contains("out of range"));
}

TEST_CASE("npy headers are parsed without recursion: a 60 KB header reads, a malformed one names what is wrong",
          "[npy]") {
  const auto dir = std::filesystem::temp_directory_path() / "ego4o_test_npy";
  std::filesystem::create_directories(dir);
  // Whitespace inside the dict is valid; std::regex's recursive matcher overflowed the stack on this.
  const auto wide = read_npy(write_raw(dir / "wide.npy", std::string(60000, ' ') + "2, 3" + std::string(100, ' '), 24));
  CHECK(wide.shape == std::vector<int64_t>{2, 3});
  CHECK(read_npy(write_raw(dir / "scalar.npy", "", 4)).size() == 1);
  CHECK(read_npy(write_raw(dir / "trailing.npy", "263,", 263 * 4)).shape == std::vector<int64_t>{263});
  CHECK_THROWS_WITH(read_npy(write_raw(dir / "negative.npy", "-263,", 263 * 4)),
                    Catch::Contains("negative.npy") && Catch::Contains("non-negative integers"));
  CHECK_THROWS_WITH(read_npy(write_raw(dir / "letters.npy", "2, x", 24)), Catch::Contains("letters.npy"));
  CHECK_THROWS_WITH(read_npy(write_raw(dir / "open.npy", "2, 3), 'extra': (1", 24)),
                    Catch::Contains("unknown key 'extra'"));
  auto raw_header = [&](const std::string& name, const std::string& header) {
    const auto path = dir / name;
    std::ofstream out(path, std::ios::binary);
    out.write("\x93NUMPY\x01\x00", 8);
    const char len[2] = {static_cast<char>(header.size() & 0xff), static_cast<char>(header.size() >> 8)};
    out.write(len, 2);
    out << header << std::string(24, '\0');
    return path.string();
  };
  CHECK_THROWS_WITH(read_npy(raw_header("long_descr.npy", "{'descr': '" + std::string(60000, 'f') +
                                                              "', 'fortran_order': False, 'shape': (6,), }\n")),
                    Catch::Contains("long_descr.npy") && Catch::Contains("not supported"));
  CHECK_THROWS_WITH(read_npy(raw_header("noshape.npy", "{'descr': '<f4', 'fortran_order': False, }\n")),
                    Catch::Contains("no shape"));
  CHECK_THROWS_WITH(read_npy(raw_header("fortran.npy", "{'descr': '<f4', 'fortran_order': True, 'shape': (6,), }\n")),
                    Catch::Contains("Fortran"));
  CHECK_THROWS_WITH(read_npy(raw_header("unterminated.npy", "{'descr': '<f4, 'shape': (6,)\n")),
                    Catch::Contains("unterminated.npy") && Catch::Contains("bad header"));
  CHECK_THROWS_WITH(read_npy(raw_header("after.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (6,), } x\n")),
                    Catch::Contains("after the dict"));
}
