// .npy writing and reading round trip, and clear errors for bad files.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "pipeline/core/npy.h"

using namespace ego4o::core;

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
