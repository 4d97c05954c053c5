// Where the shared motion data lives: $EGO4O_DATA, else ../shared/data from the working directory or the source tree.
#pragma once

#include <optional>
#include <string>

namespace ego4o::core {

// The read-only shared data folder (README of ../shared/data), if present.
std::optional<std::string> find_shared_data();

// The unpacked copy of the shared data's archives (../shared/data/unpack.sh DEST), if present:
// $EGO4O_DATA_UNPACKED, else build/data under the working directory or the source tree.
std::optional<std::string> find_unpacked_data();

}  // namespace ego4o::core
