// Locating the shared data folder.
#include "pipeline/core/paths.h"

#include <cstdlib>
#include <filesystem>

namespace ego4o::core {

namespace fs = std::filesystem;

namespace {

std::optional<std::string> first_dir(std::initializer_list<fs::path> candidates) {
  for (const auto& p : candidates) {
    std::error_code ec;
    if (!p.empty() && fs::is_directory(p, ec)) return fs::weakly_canonical(p, ec).string();
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> find_shared_data() {
  const char* env = std::getenv("EGO4O_DATA");
  if (env && *env) return first_dir({fs::path(env)});
  return first_dir({fs::path("../shared/data"), fs::path(EGO4O_SOURCE_DIR) / ".." / "shared" / "data"});
}

std::optional<std::string> find_unpacked_data() {
  const char* env = std::getenv("EGO4O_DATA_UNPACKED");
  if (env && *env) return first_dir({fs::path(env)});
  // unpack.sh mirrors the whole folder; one of its extracted archives marks a finished unpack.
  auto marker = first_dir({fs::path("build/data/cmu-amc/cmu-amc-bulk"),
                           fs::path(EGO4O_SOURCE_DIR) / "build" / "data" / "cmu-amc" / "cmu-amc-bulk"});
  if (!marker) return std::nullopt;
  return fs::path(*marker).parent_path().parent_path().string();
}

}  // namespace ego4o::core
