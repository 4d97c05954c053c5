// Minimal NumPy .npy (format 1.0/2.0) reader and writer for little-endian float32/float64 arrays.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ego4o::core {

struct NpyArray {
  std::vector<int64_t> shape;
  std::vector<double> data;  // C order, converted to double whatever the stored dtype
  int64_t size() const;
};

// Throws std::runtime_error naming the file for anything other than a C-ordered '<f4' or '<f8' array.
NpyArray read_npy(const std::string& path);
void write_npy_f32(const std::string& path, const std::vector<int64_t>& shape, const std::vector<float>& data);

}  // namespace ego4o::core
