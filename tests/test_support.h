// Helpers shared by the tests: locating the shared data, temporary folders.
#pragma once

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include "pipeline/core/paths.h"

namespace ego4o::test {

// The unpacked shared data (make data), or nullopt after a WARN naming what is missing; tests that
// need it return early then, so a machine without ../shared/data still passes the rest.
inline std::optional<std::string> unpacked_data_or_skip() {
  auto d = core::find_unpacked_data();
  if (!d) WARN("skipped: the unpacked shared data (build/data, from ../shared/data via `make data`) is absent");
  return d;
}

inline std::optional<std::string> shared_data_or_skip() {
  auto d = core::find_shared_data();
  if (!d) WARN("skipped: ../shared/data is absent");
  return d;
}

// A fresh empty temporary folder for one test.
inline std::filesystem::path temp_dir(const std::string& name) {
  auto p = std::filesystem::temp_directory_path() / ("ego4o_test_" + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

// The whole file, or "" when it cannot be read.
inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace ego4o::test
