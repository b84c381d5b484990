// printable_text, the one escape of quoted text in error messages, and
// tvray::Error applying it to every message.
#include <catch2/catch.hpp>
#include <string>

#include "tvray/base/error.hpp"
#include "tvray/base/printable_text.hpp"

using tvray::printable_text;

TEST_CASE("printable_text escapes line breaks and control characters", "[printable_text]") {
  REQUIRE(printable_text("a\nb\rc\td") == "a\\nb\\rc\\td");
  REQUIRE(printable_text(std::string("nul\0bell\x07" "esc\x1b[31m", 17)) == "nul\\x00bell\\x07esc\\x1b[31m");
  REQUIRE(printable_text("del\x7f") == "del\\x7f");
  REQUIRE(printable_text("\x0b\x0c") == "\\x0b\\x0c");
}

TEST_CASE("printable_text keeps valid UTF-8 and escapes every other byte", "[printable_text]") {
  // é (2 bytes), € (3), 😀 (4), U+10FFFF (the last code point).
  for (const std::string s : {"caf\xc3\xa9", "5 \xe2\x82\xac", "\xf0\x9f\x98\x80", "\xf4\x8f\xbf\xbf", "plain 1.5 mm"})
    REQUIRE(printable_text(s) == s);
  REQUIRE(printable_text("\xff\xfe") == "\\xff\\xfe");                  // never in UTF-8
  REQUIRE(printable_text("a\x80z") == "a\\x80z");                       // a lone continuation byte
  REQUIRE(printable_text("\xc3") == "\\xc3");                           // truncated at the end
  REQUIRE(printable_text("\xe2\x82z") == "\\xe2\\x82z");                // truncated before a letter
  REQUIRE(printable_text("\xc0\xaf") == "\\xc0\\xaf");                  // overlong '/'
  REQUIRE(printable_text("\xe0\x80\xaf") == "\\xe0\\x80\\xaf");         // overlong, 3 bytes
  REQUIRE(printable_text("\xed\xa0\x80") == "\\xed\\xa0\\x80");         // a UTF-16 surrogate
  REQUIRE(printable_text("\xf4\x90\x80\x80") == "\\xf4\\x90\\x80\\x80"); // above U+10FFFF
  REQUIRE(printable_text("\xc2\x85\xc2\x9b") == "\\xc2\\x85\\xc2\\x9b"); // C1 controls (NEL, CSI)
  REQUIRE(printable_text("\xc2\xa0") == "\xc2\xa0");                    // U+00A0, the first after C1
}

TEST_CASE("printable_text leaves backslashes alone, so escaping twice changes nothing", "[printable_text]") {
  REQUIRE(printable_text("C:\\data\\x.raw") == "C:\\data\\x.raw");
  const std::string once = printable_text("x\n\xff\xc2\x85\\y");
  REQUIRE(printable_text(once) == once);
}

TEST_CASE("tvray::Error messages are always one printable line", "[printable_text]") {
  const tvray::Error e(std::string("bad.nrrd: field '1\n2 \xff'"));
  REQUIRE(std::string(e.what()) == "bad.nrrd: field '1\\n2 \\xff'");
  REQUIRE(std::string(tvray::Error("plain").what()) == "plain");
}
