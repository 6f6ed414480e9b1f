// topology/text.cpp: escaping for one-line messages, and the guard in front of toml++.
#include "topology/text.hpp"

#include <fmt/format.h>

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
  } else if ((d.cp >= 0x80 && d.cp <= 0x9f) || d.cp == 0x2028 || d.cp == 0x2029) {
    // C1 controls (0x9b starts an escape on some terminals) and the Unicode line breaks.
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
  // four kinds of string begin and end. Anything else the parser reports itself.
  enum class In { toml, comment, basic, literal, multi_basic, multi_literal } in = In::toml;
  std::size_t line = 1, col = 0;
  std::size_t i = 0;
  if (s.substr(0, 3) == "\xef\xbb\xbf") i = 3;  // a byte-order mark, which toml++ skips
  auto at = [&](std::string what) { return TextProblem{static_cast<int>(line), static_cast<int>(col), std::move(what)}; };
  for (; i < s.size();) {
    const Decoded d = decode(s, i);
    ++col;
    if (d.len == 0) {
      return at(fmt::format("invalid UTF-8 (byte 0x{:02x}); a topology file is UTF-8 text",
                            static_cast<unsigned char>(s[i])));
    }
    if (d.len > 1 && in == In::toml) {
      std::string c;
      append_shown(c, s, i, d);
      return at(fmt::format("unexpected character '{}' (U+{:04X}) outside a string or comment, where TOML allows only ASCII",
                            c, static_cast<unsigned>(d.cp)));
    }
    const char c = s[i];
    const std::string_view rest = s.substr(i);
    std::size_t step = d.len;
    switch (in) {
      case In::toml:
        if (c == '#') {
          in = In::comment;
        } else if (rest.substr(0, 3) == "\"\"\"") {
          in = In::multi_basic, step = 3;
        } else if (rest.substr(0, 3) == "'''") {
          in = In::multi_literal, step = 3;
        } else if (c == '"') {
          in = In::basic;
        } else if (c == '\'') {
          in = In::literal;
        }
        break;
      case In::comment:
        if (c == '\n') in = In::toml;
        break;
      case In::basic:
        if (c == '\\' && i + 1 < s.size() && s[i + 1] == '"') {
          step = 2;
        } else if (c == '\\' && i + 1 < s.size() && s[i + 1] == '\\') {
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
        } else if (rest.substr(0, 3) == std::string(3, q)) {
          // Up to two more quotes belong to the string's content.
          step = 3;
          while (step < 5 && i + step < s.size() && s[i + step] == q) ++step;
          in = In::toml;
        }
        break;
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
