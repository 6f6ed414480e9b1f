// topology/text.hpp: the topology file as text, before TOML: reading it, guarding the
// parser, and printing what it holds in one-line messages.
//
// Whatever a file holds, a message about it is one line: control characters and bytes
// that are not UTF-8 are printed escaped, and a name is cut at kShownChars characters.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace topology {

/// The largest topology file read (64 MiB); a larger one is refused before it is parsed.
inline constexpr std::size_t kMaxFileBytes = std::size_t{64} << 20;
/// The most characters of a name (or any string from a file) that a message shows.
inline constexpr std::size_t kShownChars = 200;

/// `s` as a message shows it: control characters and invalid UTF-8 escaped (\n, \x1b),
/// cut after kShownChars characters with "…".
std::string shown(std::string_view s);

/// `s` with control characters and invalid UTF-8 escaped, not cut: one line.
std::string one_line(std::string_view s);

/// A place in a text that the TOML parser must not be handed, and why.
struct TextProblem {
  int line = 0, col = 0;  // 1-based; columns count characters
  std::string what;
};

/// The first place in `text` that the TOML parser must not be handed: invalid UTF-8
/// anywhere, or a non-ASCII character outside strings and comments (where TOML allows
/// none, and where toml++ 3.3 reaches an unreachable point on some). Empty if none.
std::optional<TextProblem> text_problem(std::string_view text);

}  // namespace topology
