#include "topology/text.hpp"

#include <doctest/doctest.h>

#include <string>

TEST_CASE("shown escapes control characters, ANSI escapes and bytes that are not UTF-8") {
  CHECK(topology::shown("plain") == "plain");
  CHECK(topology::shown("a\nb\tc\rd") == "a\\nb\\tc\\rd");
  CHECK(topology::shown("\x1b[31mred\x1b[0m") == "\\x1b[31mred\\x1b[0m");
  CHECK(topology::shown(std::string("nul\0", 4)) == "nul\\x00");
  CHECK(topology::shown("caf\xe9") == "caf\\xe9");            // Latin-1, not UTF-8
  CHECK(topology::shown("\xc2\x9b" "2J") == "\\u009b2J");     // C1 CSI
  CHECK(topology::shown("line\xe2\x80\xa8sep") == "line\\u2028sep");
  CHECK(topology::shown("evil\xe2\x80\xae.txt") == "evil\\u202e.txt");  // right-to-left override
  CHECK(topology::shown("a\xe2\x81\xa6" "b\xe2\x81\xa9") == "a\\u2066b\\u2069");  // isolates
  CHECK(topology::shown("café, κ0") == "café, κ0");
}

TEST_CASE("shown cuts a long name after 200 characters with an ellipsis, counting characters not bytes") {
  CHECK(topology::shown(std::string(200, 'x')) == std::string(200, 'x'));
  CHECK(topology::shown(std::string(201, 'x')) == std::string(200, 'x') + "…");
  std::string kappas;
  for (int i = 0; i < 300; ++i) kappas += "κ";
  std::string cut;
  for (int i = 0; i < 200; ++i) cut += "κ";
  CHECK(topology::shown(kappas) == cut + "…");
  CHECK(topology::one_line(std::string(300, 'x')) == std::string(300, 'x'));
}

TEST_CASE("text_problem finds non-ASCII outside strings and comments, and invalid UTF-8 anywhere") {
  auto at = [](const std::string& text) {
    const auto p = topology::text_problem(text);
    return p ? std::to_string(p->line) + ":" + std::to_string(p->col) + ": " + p->what : std::string("none");
  };
  CHECK(at("\xc3\xa9\n") == "1:1: unexpected character 'é' (U+00E9) outside a string or comment, where TOML allows only ASCII");
  CHECK(at("a = 1 # é\nb = \"é\"\nc = 'é'\nd = \"\"\"\né\"\"\"\ne = '''é'''\n") == "none");
  CHECK(at("a = \"\\\"é\" é\n") == "1:11: unexpected character 'é' (U+00E9) outside a string or comment, where TOML allows only ASCII");
  CHECK(at("a = \"\"\"x\"\"\"\"\" é\n") == "1:15: unexpected character 'é' (U+00E9) outside a string or comment, where TOML allows only ASCII");
  CHECK(at("a = \"é\nb = é\n") == "2:5: unexpected character 'é' (U+00E9) outside a string or comment, where TOML allows only ASCII");
  CHECK(at("# ok\n\xef\xbb\xbf") == "2:1: unexpected character '\xef\xbb\xbf' (U+FEFF) outside a string or comment, where TOML allows only ASCII");
  CHECK(at("\xef\xbb\xbf[network]\n") == "none");  // a leading byte-order mark
  CHECK(at("a = \"\xff\"") == "1:6: invalid UTF-8 (byte 0xff); a topology file is UTF-8 text");
  CHECK(at("a = \"\xc0\xaf\"") == "1:6: invalid UTF-8 (byte 0xc0); a topology file is UTF-8 text");          // overlong
  CHECK(at("a = \"\xed\xa0\x80\"") == "1:6: invalid UTF-8 (byte 0xed); a topology file is UTF-8 text");      // a surrogate
  CHECK(at("a = \"\xe2\x82\"") == "1:6: invalid UTF-8 (byte 0xe2); a topology file is UTF-8 text");          // short
}

TEST_CASE("text_problem finds a non-ASCII character right after a line-ending backslash, where toml++ 3.3 cannot read one") {
  auto at = [](const std::string& text) {
    const auto p = topology::text_problem(text);
    return p ? std::to_string(p->line) + ":" + std::to_string(p->col) + ": " + p->what : std::string("none");
  };
  const std::string what = ": character '¡' (U+00A1) right after a line-ending backslash in a multi-line string, which toml++ 3.3 "
                           "cannot read; put an ASCII character before it";
  CHECK(at("a = \"\"\"\\¡\"\"\"\n") == "1:9" + what);
  CHECK(at("a = \"\"\"x\\  \n\r\n  ¡\"\"\"\n") == "3:3" + what);
  CHECK(at("a = \"\"\"x\\\n  y¡\"\"\"\n") == "none");
  CHECK(at("a = \"x\\ ¡\"\n") == "none");  // a one-line string: toml++ refuses the escape itself
}

TEST_CASE("text_problem takes a quote for a string only where TOML lets one begin, as toml++ looks past any other") {
  auto at = [](const std::string& text) {
    const auto p = topology::text_problem(text);
    return p ? std::to_string(p->line) + ":" + std::to_string(p->col) + ": " + p->what : std::string("none");
  };
  const std::string outside = ": unexpected character 'é' (U+00E9) outside a string or comment, where TOML allows only ASCII";
  CHECK(at("a.\"é\" = 1\n[\"é\"]\n[a . 'é']\n[[\"é\".b]]\na = [\"x\", 'é']\nb = { \"é\" = 1, c.\"é\" = \"é\" }\nc = [\n  \"é\",\n]\n") ==
        "none");
  CHECK(at("x = 1\"\"\"é\"\"\"\n") == "1:9" + outside);     // a quote after a value
  CHECK(at("x = 1979-05-27.\"é\"\n") == "1:17" + outside);  // a '.' in a value is no dotted key
  CHECK(at("x = 1=\"é\"\n") == "1:8" + outside);            // nor is a second '='
  CHECK(at("x = \"a\" \"é\"\n") == "1:10" + outside);       // a string after a string
}
