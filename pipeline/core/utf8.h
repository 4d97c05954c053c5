// UTF-8 validation for text that leaves the process in a protobuf `string` field. proto3 parsers refuse
// such a field when it is not UTF-8, and libprotobuf only logs on the sending side, so one bad byte in a
// description or an error message would make every Status (and every control Reply) unreadable.
#pragma once

#include <string>
#include <string_view>

namespace ego4o::core {

// True when `s` is well-formed UTF-8 (RFC 3629: no overlong forms, no surrogates, at most U+10FFFF).
bool is_valid_utf8(std::string_view s);

// `s` with each ill-formed sequence replaced by one U+FFFD: a lead byte whose sequence is broken, with
// the continuation bytes it announced, or any other stray byte. `s` itself when it is valid.
std::string to_valid_utf8(std::string_view s);

}  // namespace ego4o::core
