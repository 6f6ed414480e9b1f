// topology/text.cpp: escaping for one-line messages, and the guard in front of toml++.
#include "topology/text.hpp"

#include <fmt/format.h>

#include <vector>

namespace topology {

namespace {

// Decodes the UTF-8 sequence at s[i]: its code point and length, or length 0 if it is
// not valid UTF-8 (a stray continuation byte, a short, overlong or surrogate sequence).
struct Decoded {
  char32_t cp = 0;
  std::size_t len = 0;
};
Decoded decode(std::string_view s, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = b(i);
  if (c < 0x80) return {c, 1};
  std::size_t len;
  char32_t cp;
  if (c >= 0xc2 && c <= 0xdf) {
    len = 2, cp = c & 0x1f;
  } else if (c >= 0xe0 && c <= 0xef) {
    len = 3, cp = c & 0x0f;
  } else if (c >= 0xf0 && c <= 0xf4) {
    len = 4, cp = c & 0x07;
  } else {
    return {};
  }
  if (i + len > s.size()) return {};
  for (std::size_t k = 1; k < len; ++k) {
    if ((b(i + k) & 0xc0) != 0x80) return {};
    cp = (cp << 6) | (b(i + k) & 0x3f);
  }
  const char32_t min[5] = {0, 0, 0x80, 0x800, 0x10000};
  if (cp < min[len] || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) return {};
  return {cp, len};
}

// Appends the character at s[i] (length d.len, or one bad byte) as a message shows it.
void append_shown(std::string& out, std::string_view s, std::size_t i, const Decoded& d) {
  if (d.len == 0) {
    out += fmt::format("\\x{:02x}", static_cast<unsigned char>(s[i]));
  } else if (d.cp == '\n') {
    out += "\\n";
  } else if (d.cp == '\t') {
    out += "\\t";
  } else if (d.cp == '\r') {
    out += "\\r";
  } else if (d.cp < 0x20 || d.cp == 0x7f) {
    out += fmt::format("\\x{:02x}", static_cast<unsigned>(d.cp));
  } else if ((d.cp >= 0x80 && d.cp <= 0x9f) || d.cp == 0x2028 || d.cp == 0x2029 || (d.cp >= 0x202a && d.cp <= 0x202e) ||
             (d.cp >= 0x2066 && d.cp <= 0x2069) || d.cp == 0x200e || d.cp == 0x200f || d.cp == 0x061c) {
    // C1 controls (0x9b starts an escape on some terminals), the Unicode line breaks, and
    // the bidirectional controls, which reorder the rest of the line as shown.
    out += fmt::format("\\u{:04x}", static_cast<unsigned>(d.cp));
  } else {
    out.append(s.substr(i, d.len));
  }
}

std::string escape(std::string_view s, std::size_t max_chars) {
  std::string out;
  std::size_t chars = 0;
  for (std::size_t i = 0; i < s.size();) {
    if (chars == max_chars) return out + "…";
    const Decoded d = decode(s, i);
    append_shown(out, s, i, d);
    i += d.len ? d.len : 1;
    ++chars;
  }
  return out;
}

}  // namespace

std::string shown(std::string_view s) { return escape(s, kShownChars); }

std::string one_line(std::string_view s) { return escape(s, std::string_view::npos); }

std::optional<TextProblem> text_problem(std::string_view s) {
  // One pass over the text, knowing only what TOML needs here: where comments and the
  // four kinds of string begin and end. A quote begins a string only where TOML lets
  // one begin, at the start of a key or a value: anywhere else (after a value, "1'x'")
  // the parser refuses it, but its look-ahead reads past it first, so what follows is
  // not string content. Anything else wrong the parser reports itself.
  enum class In { toml, comment, basic, literal, multi_basic, multi_literal } in = In::toml;
  bool expect = true;      // a key or a value may begin here
  bool key = true;         // ...and it is a key, which a '.' continues
  std::vector<char> open;  // brackets open outside strings: '[' an array, '{' an inline table, 'h' a header
  auto line_starts = [&] { expect = true, key = open.empty() || open.back() == '{'; };
  std::size_t line = 1, col = 0;
  std::size_t i = 0;
  if (s.substr(0, 3) == "\xef\xbb\xbf") i = 3;  // a byte-order mark, which toml++ skips
  auto at = [&](std::size_t l, std::size_t k, std::string what) {
    return TextProblem{static_cast<int>(l), static_cast<int>(k), std::move(what)};
  };
  auto bad_byte = [](unsigned char b) { return fmt::format("invalid UTF-8 (byte 0x{:02x}); a topology file is UTF-8 text", b); };
  for (; i < s.size();) {
    const Decoded d = decode(s, i);
    ++col;
    if (d.len == 0) return at(line, col, bad_byte(static_cast<unsigned char>(s[i])));
    if (d.len > 1 && in == In::toml) {
      std::string c;
      append_shown(c, s, i, d);
      return at(line, col,
                fmt::format("unexpected character '{}' (U+{:04X}) outside a string or comment, where TOML allows only ASCII",
                            c, static_cast<unsigned>(d.cp)));
    }
    const char c = s[i];
    const std::string_view rest = s.substr(i);
    std::size_t step = d.len;
    const In was = in;
    switch (in) {
      case In::toml: {
        const char top = open.empty() ? '\0' : open.back();
        if (c == '#') {
          in = In::comment;
        } else if ((c == '"' || c == '\'') && !expect) {
          // A stray quote: ordinary text here.
        } else if (rest.substr(0, 3) == R"(""")") {
          in = In::multi_basic, step = 3;
        } else if (rest.substr(0, 3) == "'''") {
          in = In::multi_literal, step = 3;
        } else if (c == '"') {
          in = In::basic;
        } else if (c == '\'') {
          in = In::literal;
        } else if (c == ' ' || c == '\t' || c == '\r') {
          // whitespace changes nothing
        } else if (c == '\n') {
          line_starts();
        } else if (c == '=' && key && !expect) {
          expect = true, key = false;
        } else if (c == '.' && key && !expect) {
          expect = true;
        } else if (c == '[' && expect) {
          open.push_back(key && (open.empty() || top == 'h') ? 'h' : '[');
          key = open.back() == 'h';
        } else if (c == '{' && expect && !key) {
          open.push_back('{'), key = true;
        } else if (c == ',' && (top == '[' || top == '{') && !expect) {
          expect = true, key = top == '{';
        } else if ((c == ']' || c == '}') && !open.empty()) {
          open.pop_back(), expect = false, key = !open.empty() && open.back() == 'h';
        } else {
          expect = false;
        }
        break;
      }
      case In::comment:
        if (c == '\n') in = In::toml, line_starts();
        break;
      case In::basic:
        if (c == '\\' && i + 1 < s.size() && (s[i + 1] == '"' || s[i + 1] == '\\')) {
          step = 2;
        } else if (c == '"' || c == '\n') {  // an unterminated string is the parser's to report
          in = In::toml;
        }
        break;
      case In::literal:
        if (c == '\'' || c == '\n') in = In::toml;
        break;
      case In::multi_basic:
      case In::multi_literal: {
        const char q = in == In::multi_basic ? '"' : '\'';
        if (in == In::multi_basic && c == '\\' && i + 1 < s.size() && (s[i + 1] == '"' || s[i + 1] == '\\')) {
          step = 2;
        } else if (in == In::multi_basic && c == '\\') {
          // A line-ending backslash trims the whitespace after it; toml++ 3.3 reaches an
          // unreachable point when what follows is not ASCII (valid TOML though it is).
          std::size_t j = i + 1, l = line, k = col;
          for (; j < s.size() && (s[j] == ' ' || s[j] == '\t' || s[j] == '\r' || s[j] == '\n'); ++j) {
            if (s[j] == '\n') {
              ++l, k = 0;
            } else {
              ++k;
            }
          }
          if (j < s.size() && static_cast<unsigned char>(s[j]) >= 0x80) {
            const Decoded e = decode(s, j);
            if (e.len == 0) return at(l, k + 1, bad_byte(static_cast<unsigned char>(s[j])));
            std::string shown_c;
            append_shown(shown_c, s, j, e);
            return at(l, k + 1,
                      fmt::format("character '{}' (U+{:04X}) right after a line-ending backslash in a multi-line string, "
                                  "which toml++ 3.3 cannot read; put an ASCII character before it",
                                  shown_c, static_cast<unsigned>(e.cp)));
          }
        } else if (rest.substr(0, 3) == std::string(3, q)) {
          // Up to two more quotes belong to the string's content.
          step = 3;
          while (step < 5 && i + step < s.size() && s[i + step] == q) ++step;
          in = In::toml;
        }
        break;
      }
    }
    if (was != In::toml && was != In::comment && in == In::toml) {  // a string has ended
      if (c == '\n') {
        line_starts();
      } else {
        expect = false;
      }
    }
    // A step of several bytes is ASCII quotes and escapes: never a line break.
    if (c == '\n') {
      ++line, col = 0;
    } else {
      col += step - d.len;
    }
    i += step;
  }
  return std::nullopt;
}

}  // namespace topology
