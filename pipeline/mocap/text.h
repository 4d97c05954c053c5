// Byte-level helpers shared by the importers: whole-file reading, line iteration (CRLF or LF), tokens, numbers.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "pipeline/mocap/mocap.h"

namespace ego4o::mocap::text {

// The file's bytes, unchanged (no encoding assumed: HDM05 headers hold Latin-1 bytes). Throws
// std::runtime_error naming the file when it cannot be read.
std::string read_file(const std::string& path);

// Walks the lines of a buffer; a trailing '\r' is stripped, so CRLF, LF and mixed files read alike.
class LineReader {
 public:
  LineReader(std::string_view buf, std::string file) : buf_(buf), file_(std::move(file)) {}
  bool next(std::string_view& line);  // false at the end
  int line_no() const { return line_no_; }
  bool at_end() const { return pos_ >= buf_.size(); }
  const std::string& file() const { return file_; }
  [[noreturn]] void fail(const std::string& message) const { throw ParseError(file_, line_no_, message); }

 private:
  std::string_view buf_;
  size_t pos_ = 0;
  int line_no_ = 0;
  std::string file_;
};

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }
std::string_view trim(std::string_view s);

// Splits on runs of whitespace into `out` (cleared first); returns the count.
size_t split_ws(std::string_view s, std::vector<std::string_view>& out);
// Splits on a single separator character, trimming each field.
size_t split_char(std::string_view s, char sep, std::vector<std::string_view>& out);

// Parses the whole token as a finite double (a leading '+' is allowed); false on anything else.
bool parse_double(std::string_view tok, double& out);
bool parse_int(std::string_view tok, long& out);

// As above, but on failure the reader's fail() names the file, the line and what was expected.
double need_double(const LineReader& r, std::string_view tok, std::string_view what);
long need_int(const LineReader& r, std::string_view tok, std::string_view what);

bool iequals(std::string_view a, std::string_view b);
std::string quoted(std::string_view s);  // 'token' with control/non-ASCII bytes shown as \xNN, cut at 40 chars

}  // namespace ego4o::mocap::text
