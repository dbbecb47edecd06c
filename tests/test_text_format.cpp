// Tests of io/text_format: message_line escapes control bytes (a NUL no longer cuts the message, an
// escape sequence no longer reaches the terminal) and keeps a long message's start and its rule at
// the end; csv_field quotes every text field alike; shortest round-trips a double.
#include <catch2/catch.hpp>

#include <string>

#include "io/config_json.h"
#include "io/text_format.h"

using namespace sadfor::app;

TEST_CASE("text format: message_line escapes control bytes and keeps one line") {
  const std::string raw = std::string("design.b") + '\0' + "x: value 1\n\x1b[31m: rule\x7f";
  const std::string line = message_line(raw);
  CHECK(line == "design.b\\x00x: value 1\\x0a\\x1b[31m: rule\\x7f");
  CHECK(line.find('\n') == std::string::npos);
  CHECK(message_line("plain: value 2: must be > 0") == "plain: value 2: must be > 0");
  // Bytes of UTF-8 text are not control bytes.
  CHECK(message_line("\xc2\xb5m") == "\xc2\xb5m");
}

TEST_CASE("text format: a long message keeps its start and its rule") {
  const std::string raw = "design.variant: value \"" + std::string(100000, 'x') + "\": must be one of V1, V2, V3";
  const std::string line = message_line(raw, 2000);
  CHECK(line.size() < 2100);
  CHECK(line.rfind("design.variant: value \"xxx", 0) == 0);
  CHECK(line.find("must be one of V1, V2, V3") != std::string::npos);
  CHECK(line.find("bytes ...]") != std::string::npos);
}

TEST_CASE("text format: an InputError carries the escaped line") {
  const InputError e(std::string("k") + '\0' + "ey: value 1: rule");
  CHECK(std::string(e.what()) == "k\\x00ey: value 1: rule");
}

TEST_CASE("text format: csv_field quotes every text field, doubles inner quotes and keeps a record on one line") {
  CHECK(csv_field("status [min e_r=0]") == "\"status [min e_r=0]\"");
  CHECK(csv_field("two\nlines\r") == "\"two lines \"");
  CHECK(csv_field("status [min, rough e_r=0]") == "\"status [min, rough e_r=0]\"");
  CHECK(csv_field("say \"hi\"") == "\"say \"\"hi\"\"\"");
}

TEST_CASE("text format: shortest reads back to the same double") {
  CHECK(sadfor::app::shortest(0.1) == "0.1");
  CHECK(sadfor::app::shortest(-2.5e-7) == "-2.5e-07");
  CHECK(sadfor::app::shortest(400) == "400");
  for (const double v : {1.0 / 3.0, 6.02214076e23, -0.0, 123456789.125}) {
    CHECK(std::stod(sadfor::app::shortest(v)) == v);
  }
}

TEST_CASE("text format: percent shows a fraction with one decimal and its sign") {
  CHECK(percent(0.0123) == "1.2 %");
  CHECK(percent(-0.0501) == "-5.0 %");
  CHECK(percent(0.0) == "0.0 %");
}

// ---- reproducers of the adversarial pass (issue 22) --------------------------------------------

namespace {

/// Whether s is well-formed UTF-8 (no stray continuation, no truncated or overlong sequence, no
/// surrogate, nothing above U+10FFFF).
bool valid_utf8(const std::string& s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    const std::size_t n = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xe ? 3 : (c >> 3) == 0x1e ? 4 : 0;
    if (n == 0 || i + n > s.size() || (n == 2 && c < 0xc2)) return false;
    unsigned cp = n == 1 ? c : c & (0x7f >> n);
    for (std::size_t k = 1; k < n; ++k) {
      const unsigned char d = static_cast<unsigned char>(s[i + k]);
      if ((d >> 6) != 0x2) return false;
      cp = (cp << 6) | (d & 0x3f);
    }
    if ((n == 3 && cp < 0x800) || (n == 4 && (cp < 0x10000 || cp > 0x10ffff)) || (cp >= 0xd800 && cp <= 0xdfff)) return false;
    i += n;
  }
  return true;
}

}  // namespace

TEST_CASE("text format: message_line escapes invalid UTF-8 and keeps valid UTF-8 (issue 22 item 14)") {
  // A stray continuation byte, a truncated sequence, an overlong NUL, a surrogate, a byte above
  // U+10FFFF and a lone 0xff, each echoed raw by the parent commit.
  const std::string raw = "name \x80 \xe2\x82 \xc0\x80 \xed\xa0\x80 \xf4\x90\x80\x80 \xff: rule";
  const std::string line = message_line(raw);
  CHECK(valid_utf8(line));
  CHECK(line == "name \\x80 \\xe2\\x82 \\xc0\\x80 \\xed\\xa0\\x80 \\xf4\\x90\\x80\\x80 \\xff: rule");
  // Valid multi-byte text (µ, €, 𝜆) passes unchanged.
  CHECK(message_line("\xc2\xb5 \xe2\x82\xac \xf0\x9d\x9c\x86") == "\xc2\xb5 \xe2\x82\xac \xf0\x9d\x9c\x86");
  // A sequence at a cut of the length limit is not left half: the start keeps 1500 of 2000 bytes,
  // and the euro sign spans bytes 1499 to 1501; the end keeps 500, and a mu spans its first byte.
  const std::string cut = message_line(std::string(1499, 'a') + "\xe2\x82\xac" + std::string(3000, 'b') + "\xc2\xb5" + std::string(499, 'c'), 2000);
  CHECK(valid_utf8(cut));
  CHECK(cut.rfind(std::string(1499, 'a') + " [... ", 0) == 0);
  CHECK(cut.size() < 2100);
}
