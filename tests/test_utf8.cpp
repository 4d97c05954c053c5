// UTF-8 validation and repair for the text the daemon puts into protobuf string fields.
#include <catch2/catch.hpp>

#include <string>

#include "pipeline/core/utf8.h"

using ego4o::core::is_valid_utf8;
using ego4o::core::to_valid_utf8;
using namespace std::string_literals;

TEST_CASE("well-formed UTF-8 is accepted, from ASCII to four-byte sequences", "[utf8]") {
  CHECK(is_valid_utf8(""));
  CHECK(is_valid_utf8("a person walks"));
  CHECK(is_valid_utf8("caf\xc3\xa9"));       // U+00E9
  CHECK(is_valid_utf8("\xe2\x82\xac 5"));    // U+20AC
  CHECK(is_valid_utf8("\xf0\x9f\x9a\xb6"));  // U+1F6B6
  CHECK(is_valid_utf8("\xf4\x8f\xbf\xbf"));  // U+10FFFF, the last code point
  CHECK(is_valid_utf8("\xed\x9f\xbf"));      // U+D7FF, just below the surrogates
  CHECK(is_valid_utf8("nul \0 inside"s));    // NUL is a valid code point
}

TEST_CASE("ill-formed UTF-8 is refused: Latin-1, truncations, overlongs, surrogates, beyond U+10FFFF", "[utf8]") {
  CHECK_FALSE(is_valid_utf8("caf\xe9"));           // Latin-1 e-acute
  CHECK_FALSE(is_valid_utf8("\xc3"));              // cut after the lead byte
  CHECK_FALSE(is_valid_utf8("\xe2\x82"));          // cut inside a three-byte sequence
  CHECK_FALSE(is_valid_utf8("\x80"));              // a lone continuation byte
  CHECK_FALSE(is_valid_utf8("\xc0\xaf"));          // overlong '/'
  CHECK_FALSE(is_valid_utf8("\xe0\x80\xaf"));      // overlong, three bytes
  CHECK_FALSE(is_valid_utf8("\xf0\x80\x80\xaf"));  // overlong, four bytes
  CHECK_FALSE(is_valid_utf8("\xed\xa0\x80"));      // U+D800, a surrogate
  CHECK_FALSE(is_valid_utf8("\xf4\x90\x80\x80"));  // U+110000
  CHECK_FALSE(is_valid_utf8("\xff"));
  CHECK_FALSE(is_valid_utf8("\xc3\x28"));  // lead byte, then not a continuation
}

TEST_CASE("repair replaces each ill-formed sequence by one U+FFFD and keeps everything else", "[utf8]") {
  const std::string r = "\xef\xbf\xbd";
  CHECK(to_valid_utf8("a person walks") == "a person walks");
  CHECK(to_valid_utf8("caf\xe9") == "caf" + r);
  CHECK(to_valid_utf8("caf\xe9 au lait") == "caf" + r + " au lait");
  CHECK(to_valid_utf8("\xe2\x82"
                      "A") == r + "A");  // a truncated sequence is one replacement
  CHECK(to_valid_utf8("\xff\xfe") == r + r);
  CHECK(to_valid_utf8("\xc0\xaf") == r + r);  // C0 is never a lead byte: two stray bytes
  CHECK(to_valid_utf8("ok \xc3\xa9 \x80\x80 end") == "ok \xc3\xa9 " + r + r + " end");
  for (const char* bad : {"caf\xe9", "\xe2\x82", "\xed\xa0\x80", "\xf4\x90\x80\x80", "\xc0\xaf"})
    CHECK(is_valid_utf8(to_valid_utf8(bad)));
}
