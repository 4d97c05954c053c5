// NumPy .npy reading and writing (the format is a magic string, a header dict, then raw data).
#include "pipeline/core/npy.h"

#include <charconv>
#include <cstring>
#include <fstream>
#include <limits>
#include <stdexcept>

namespace ego4o::core {

int64_t NpyArray::size() const {
  int64_t n = 1;
  for (auto d : shape) n *= d;  // read_npy bounds the product by the file's size
  return n;
}

namespace {

struct NpyHeader {
  std::string descr;
  bool fortran_order = false;
  std::vector<int64_t> shape;
};

// The header is a Python dict literal: {'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), } padded with
// spaces and a newline. A small scanner rather than std::regex, whose recursive matcher overflows the stack on
// the long (and valid) runs of whitespace a 64 KiB header may hold.
template <typename Fail>
NpyHeader parse_npy_header(const std::string& text, const Fail& fail) {
  size_t i = 0;
  auto where = [&] { return " at header byte " + std::to_string(i); };
  auto ws = [&] {
    while (i < text.size() && (text[i] == ' ' || text[i] == '\t' || text[i] == '\n' || text[i] == '\r')) ++i;
  };
  // Skips whitespace, then takes `c` if it comes next.
  auto accept = [&](char c) {
    ws();
    if (i >= text.size() || text[i] != c) return false;
    ++i;
    return true;
  };
  auto expect = [&](char c) {
    if (!accept(c)) throw fail(std::string("bad header: expected '") + c + "'" + where());
  };
  auto string_lit = [&] {
    ws();
    if (i >= text.size() || (text[i] != '\'' && text[i] != '"')) throw fail("bad header: expected a string" + where());
    const char q = text[i++];
    const size_t close = text.find(q, i);
    if (close == std::string::npos) throw fail("bad header: unterminated string" + where());
    std::string v = text.substr(i, close - i);
    i = close + 1;
    return v;
  };
  NpyHeader h;
  bool have_descr = false, have_shape = false;
  expect('{');
  while (!accept('}')) {
    const std::string key = string_lit();
    expect(':');
    ws();
    if (key == "descr") {
      h.descr = string_lit();
      have_descr = true;
    } else if (key == "fortran_order") {
      if (text.compare(i, 4, "True") == 0) {
        h.fortran_order = true;
        i += 4;
      } else if (text.compare(i, 5, "False") == 0) {
        i += 5;
      } else {
        throw fail("bad header: fortran_order must be True or False" + where());
      }
    } else if (key == "shape") {
      expect('(');
      while (!accept(')')) {
        int64_t v = 0;
        const auto r = std::from_chars(text.data() + i, text.data() + text.size(), v);
        if (r.ec == std::errc::result_out_of_range) throw fail("shape dimension out of range" + where());
        if (r.ec != std::errc() || v < 0) throw fail("bad header: shape must hold non-negative integers" + where());
        i = static_cast<size_t>(r.ptr - text.data());
        h.shape.push_back(v);
        if (!accept(',') && (i >= text.size() || text[i] != ')')) {
          throw fail("bad header: expected ',' or ')' in shape" + where());
        }
      }
      have_shape = true;
    } else {
      throw fail("bad header: unknown key '" + key + "'" + where());
    }
    if (!accept(',') && (i >= text.size() || text[i] != '}')) throw fail("bad header: expected ',' or '}'" + where());
  }
  ws();
  if (i != text.size()) throw fail("bad header: unexpected text after the dict" + where());
  if (!have_descr) throw fail("no descr in header");
  if (!have_shape) throw fail("no shape in header");
  return h;
}

}  // namespace

NpyArray read_npy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  auto fail = [&](const std::string& why) { return std::runtime_error(path + ": " + why); };
  char magic[8];
  if (!in.read(magic, 8) || std::memcmp(magic, "\x93NUMPY", 6) != 0) throw fail("not a .npy file");
  const int major = static_cast<unsigned char>(magic[6]);
  uint32_t header_len = 0;
  if (major == 1) {
    unsigned char b[2];
    if (!in.read(reinterpret_cast<char*>(b), 2)) throw fail("truncated header");
    header_len = b[0] | (b[1] << 8);
  } else if (major == 2 || major == 3) {
    unsigned char b[4];
    if (!in.read(reinterpret_cast<char*>(b), 4)) throw fail("truncated header");
    header_len = b[0] | (b[1] << 8) | (b[2] << 16) | (static_cast<uint32_t>(b[3]) << 24);
  } else {
    throw fail("unsupported .npy version " + std::to_string(major));
  }
  if (header_len > (1u << 20)) throw fail("header too large");
  std::string header(header_len, '\0');
  if (!in.read(header.data(), header_len)) throw fail("truncated header");

  const NpyHeader h = parse_npy_header(header, fail);
  const std::string& descr = h.descr;
  if (descr != "<f4" && descr != "<f8") {
    throw fail("dtype " + (descr.size() > 40 ? descr.substr(0, 40) + "..." : descr) +
               " not supported (need <f4 or <f8)");
  }
  if (h.fortran_order) throw fail("Fortran-ordered arrays are not supported");
  NpyArray a;
  std::string dims;
  for (size_t i = 0; i < h.shape.size(); ++i) dims += (i ? ", " : "") + std::to_string(h.shape[i]);
  // The shape decides the allocation, so it is checked against the bytes the file holds before any is made.
  const int64_t itemsize = descr == "<f4" ? 4 : 8;
  int64_t n = 1;
  for (const int64_t v : h.shape) {
    if (v > 0 && n > std::numeric_limits<int64_t>::max() / itemsize / v) throw fail("shape (" + dims + ") too large");
    n *= v;
    a.shape.push_back(v);
  }
  const std::streamoff data_start = in.tellg();
  in.seekg(0, std::ios::end);
  const std::streamoff data_bytes = in.tellg() - data_start;
  in.seekg(data_start);
  if (data_bytes != n * itemsize) {
    throw fail("shape (" + dims + ") of " + descr + " needs " + std::to_string(n * itemsize) +
               " data bytes, the file has " + std::to_string(data_bytes));
  }
  a.data.resize(static_cast<size_t>(n));
  if (descr == "<f4") {
    std::vector<float> buf(static_cast<size_t>(n));
    if (!in.read(reinterpret_cast<char*>(buf.data()), n * 4)) throw fail("truncated data");
    for (int64_t i = 0; i < n; ++i) a.data[i] = buf[i];
  } else {
    if (!in.read(reinterpret_cast<char*>(a.data.data()), n * 8)) throw fail("truncated data");
  }
  return a;
}

void write_npy_f32(const std::string& path, const std::vector<int64_t>& shape, const std::vector<float>& data) {
  std::string dims;
  for (auto d : shape) dims += std::to_string(d) + ",";
  if (shape.size() > 1) dims.pop_back();
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + dims + "), }";
  const size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error(path + ": cannot write");
  out.write("\x93NUMPY\x01\x00", 8);
  const uint16_t len = static_cast<uint16_t>(header.size());
  const unsigned char lb[2] = {static_cast<unsigned char>(len & 0xff), static_cast<unsigned char>(len >> 8)};
  out.write(reinterpret_cast<const char*>(lb), 2);
  out.write(header.data(), static_cast<long>(header.size()));
  out.write(reinterpret_cast<const char*>(data.data()), static_cast<long>(data.size() * 4));
  out.close();  // the last flush can fail (a full disk): checked after it
  if (!out) throw std::runtime_error(path + ": write failed");
}

}  // namespace ego4o::core
