// Byte-level helpers shared by the importers.
#include "pipeline/mocap/text.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace ego4o::mocap {

ParseError::ParseError(std::string file, int line, const std::string& message)
    : std::runtime_error(file + ":" + std::to_string(line) + ": " + message), file_(std::move(file)), line_(line) {}

int SourceMotion::find_joint(std::string_view name) const {
  for (size_t j = 0; j < joint_names.size(); ++j) {
    if (joint_names[j] == name) return static_cast<int>(j);
  }
  return -1;
}

namespace text {

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw std::runtime_error(path + ": read error");
  return std::move(ss).str();
}

bool LineReader::next(std::string_view& line) {
  if (pos_ >= buf_.size()) return false;
  const size_t nl = buf_.find('\n', pos_);
  const size_t end = nl == std::string_view::npos ? buf_.size() : nl;
  line = buf_.substr(pos_, end - pos_);
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  pos_ = nl == std::string_view::npos ? buf_.size() : nl + 1;
  ++line_no_;
  return true;
}

std::string_view trim(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && is_space(s[b])) ++b;
  while (e > b && is_space(s[e - 1])) --e;
  return s.substr(b, e - b);
}

size_t split_ws(std::string_view s, std::vector<std::string_view>& out) {
  out.clear();
  size_t i = 0;
  const size_t n = s.size();
  while (i < n) {
    while (i < n && is_space(s[i])) ++i;
    if (i >= n) break;
    const size_t b = i;
    while (i < n && !is_space(s[i])) ++i;
    out.push_back(s.substr(b, i - b));
  }
  return out.size();
}

size_t split_char(std::string_view s, char sep, std::vector<std::string_view>& out) {
  out.clear();
  size_t b = 0;
  for (;;) {
    const size_t e = s.find(sep, b);
    out.push_back(trim(s.substr(b, e == std::string_view::npos ? std::string_view::npos : e - b)));
    if (e == std::string_view::npos) break;
    b = e + 1;
  }
  return out.size();
}

bool parse_double(std::string_view tok, double& out) {
  // from_chars takes no '+', so it is stripped; a sign after it ("+-1") is not a number.
  if (!tok.empty() && tok.front() == '+') {
    tok.remove_prefix(1);
    if (!tok.empty() && (tok.front() == '-' || tok.front() == '+')) return false;
  }
  if (tok.empty()) return false;
  const char* first = tok.data();
  const char* last = first + tok.size();
  auto [ptr, ec] = std::from_chars(first, last, out, std::chars_format::general);
  return ec == std::errc() && ptr == last && std::isfinite(out);
}

bool parse_int(std::string_view tok, long& out) {
  if (!tok.empty() && tok.front() == '+') {
    tok.remove_prefix(1);
    if (!tok.empty() && (tok.front() == '-' || tok.front() == '+')) return false;
  }
  if (tok.empty()) return false;
  auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  return ec == std::errc() && ptr == tok.data() + tok.size();
}

double need_double(const LineReader& r, std::string_view tok, std::string_view what) {
  double v;
  if (!parse_double(tok, v)) r.fail("bad number " + quoted(tok) + " for " + std::string(what));
  return v;
}

long need_int(const LineReader& r, std::string_view tok, std::string_view what) {
  long v;
  if (!parse_int(tok, v)) r.fail("bad integer " + quoted(tok) + " for " + std::string(what));
  return v;
}

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    char x = a[i], y = b[i];
    if (x >= 'A' && x <= 'Z') x = static_cast<char>(x - 'A' + 'a');
    if (y >= 'A' && y <= 'Z') y = static_cast<char>(y - 'A' + 'a');
    if (x != y) return false;
  }
  return true;
}

std::string quoted(std::string_view s) {
  std::string out = "'";
  const size_t n = std::min<size_t>(s.size(), 40);
  for (size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c >= 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", c);
      out += buf;
    } else {
      out.push_back(static_cast<char>(c));
    }
  }
  if (s.size() > n) out += "...";
  out += "'";
  return out;
}

}  // namespace text
}  // namespace ego4o::mocap
