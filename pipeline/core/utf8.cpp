#include "pipeline/core/utf8.h"

#include <cstdint>

namespace ego4o::core {
namespace {

// The length a byte announces as the start of a sequence: 1 for ASCII, 2-4 for a lead byte, 0 for a
// continuation byte or a byte that never starts one (C0, C1, F5-FF).
size_t announced_length(uint8_t c) {
  if (c < 0x80) return 1;
  if (c >= 0xc2 && c <= 0xdf) return 2;
  if (c >= 0xe0 && c <= 0xef) return 3;
  if (c >= 0xf0 && c <= 0xf4) return 4;
  return 0;
}

// Length of the well-formed sequence starting at s[i], or 0 when the bytes there are not one.
size_t sequence_length(std::string_view s, size_t i) {
  const auto b = [&](size_t k) { return static_cast<uint8_t>(s[k]); };
  const uint8_t c = b(i);
  const size_t n = announced_length(c);
  if (n <= 1) return n;
  uint8_t lo = 0x80, hi = 0xbf;  // the allowed range of the second byte (Unicode table 3-7)
  if (c == 0xe0) lo = 0xa0;      // overlong
  if (c == 0xed) hi = 0x9f;      // surrogates
  if (c == 0xf0) lo = 0x90;      // overlong
  if (c == 0xf4) hi = 0x8f;      // above U+10FFFF
  if (i + n > s.size()) return 0;
  if (b(i + 1) < lo || b(i + 1) > hi) return 0;
  for (size_t k = 2; k < n; ++k)
    if ((b(i + k) & 0xc0) != 0x80) return 0;
  return n;
}

}  // namespace

bool is_valid_utf8(std::string_view s) {
  for (size_t i = 0; i < s.size();) {
    const size_t n = sequence_length(s, i);
    if (n == 0) return false;
    i += n;
  }
  return true;
}

std::string to_valid_utf8(std::string_view s) {
  if (is_valid_utf8(s)) return std::string(s);
  std::string out;
  out.reserve(s.size() + 8);
  for (size_t i = 0; i < s.size();) {
    const size_t n = sequence_length(s, i);
    if (n > 0) {
      out.append(s.substr(i, n));
      i += n;
      continue;
    }
    out += "\xef\xbf\xbd";  // U+FFFD
    // A lead byte takes the continuation bytes it announced with it; any other stray byte goes alone.
    const size_t announced = announced_length(static_cast<uint8_t>(s[i++]));
    for (size_t k = 1; k < announced && i < s.size() && (static_cast<uint8_t>(s[i]) & 0xc0) == 0x80; ++k) ++i;
  }
  return out;
}

}  // namespace ego4o::core
