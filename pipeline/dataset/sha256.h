// SHA-256 of a byte string (FIPS 180-4), for dataset provenance in model directories.
#pragma once

#include <string>
#include <string_view>

namespace ego4o::dataset {

std::string sha256_hex(std::string_view bytes);

}  // namespace ego4o::dataset
