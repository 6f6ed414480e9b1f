// topology/values.cpp: reading a topology file's values: each checked for its type and
// range, with a one-line message naming its place.
#include <fmt/format.h>

#include <algorithm>

#include "topology/reading.hpp"

namespace topology {

Where where(const std::string& file, const toml::source_region& s) {
  // A value set from the command line carries its setting as its place (settings.cpp).
  if (s.path && s.path->starts_with("--set ")) return {*s.path, 0, 0};
  return {file, static_cast<int>(s.begin.line), static_cast<int>(s.begin.column)};
}

// A table may hold only the keys its section defines: a misspelt key is an error, not
// a value silently left at its default.
void check_keys(const toml::table& t, std::vector<std::string> known, const std::string& file, const std::string& in) {
  for (const auto& [key, node] : t) {
    if (std::find(known.begin(), known.end(), key.str()) == known.end()) {
      std::sort(known.begin(), known.end());
      throw Error(where(file, key.source()),
                  fmt::format("unknown key '{}' in {}; known: {}", shown(key.str()), in, join(known)));
    }
  }
}

// What a value is, for "found ..." in messages.
std::string found(const toml::node& n) {
  if (n.is_string()) return "a string";
  if (n.is_integer()) return "an integer";
  if (n.is_floating_point()) return fmt::format("{}", n.as_floating_point()->get());
  if (n.is_boolean()) return "a boolean";
  if (n.is_array()) return "an array";
  if (n.is_table()) return "a table";
  return "a date or time";
}

// Reads the tables of an array-of-tables key ([[processor]] and the like), each with
// only the keys it may hold.
std::vector<toml::table*> tables(toml::table& root, const char* key, const std::string& file,
                                 const std::vector<std::string>& keys) {
  std::vector<toml::table*> out;
  toml::node* n = root.get(key);
  if (!n) return out;
  toml::array* a = n->as_array();
  if (!a) throw Error(where(file, n->source()), fmt::format("'{}' must be an array of tables ([[{}]])", key, key));
  for (toml::node& e : *a) {
    if (!e.is_table()) throw Error(where(file, e.source()), fmt::format("each '{}' entry must be a table", key));
    check_keys(*e.as_table(), keys, file, fmt::format("[[{}]]", key));
    out.push_back(e.as_table());
  }
  return out;
}

// A required or optional string field, with a clear message when it is the wrong type.
std::string text(const toml::table& t, const char* key, const std::string& file, const std::string& what,
                 const char* fallback) {
  const toml::node* n = t.get(key);
  if (!n) {
    if (fallback) return fallback;
    throw Error(where(file, t.source()), fmt::format("{} needs '{}' (a string)", what, key));
  }
  if (!n->is_string()) throw Error(where(file, n->source()), fmt::format("{}: '{}' must be a string", what, key));
  return n->as_string()->get();
}

// A name others refer to: a string, not empty.
std::string name(const toml::table& t, const char* key, const std::string& file, const std::string& what) {
  std::string s = text(t, key, file, what);
  if (s.empty()) throw Error(where(file, t.get(key)->source()), fmt::format("{}: '{}' must not be empty", what, key));
  return s;
}

// A finite number in [lo, hi] (an integer is a number too).
double num(const toml::table& t, const char* key, double fallback, double lo, double hi, const std::string& file,
           const std::string& what) {
  const toml::node* n = t.get(key);
  if (!n) return fallback;
  if (!n->is_number()) throw Error(where(file, n->source()), fmt::format("{}: '{}' must be a number, found {}", what, key, found(*n)));
  const double v = number_of(*n);
  if (!(v >= lo && v <= hi)) {  // NaN fails both
    throw Error(where(file, n->source()), fmt::format("{}: '{}' = {} is out of range; valid: {} to {}", what, key, number_text(*n), lo, hi));
  }
  return v;
}

// A finite integer in [lo, hi], written as one (0.5 and 1.0 are refused).
int whole(const toml::table& t, const char* key, int fallback, int lo, int hi, const std::string& file, const std::string& what) {
  const toml::node* n = t.get(key);
  if (!n) return fallback;
  if (!n->is_integer()) throw Error(where(file, n->source()), fmt::format("{}: '{}' must be an integer, found {}", what, key, found(*n)));
  const std::int64_t v = *n->value<std::int64_t>();
  if (v < lo || v > hi) throw Error(where(file, n->source()), fmt::format("{}: '{}' = {} is out of range; valid: {} to {}", what, key, v, lo, hi));
  return static_cast<int>(v);
}

// Digits only, at most `max_digits` of them: no sign, space or suffix ("+0", "4xyz").
std::optional<long> digits(std::string_view s, std::size_t max_digits) {
  if (s.empty() || s.size() > max_digits) return std::nullopt;
  long n = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return std::nullopt;
    n = n * 10 + (c - '0');
  }
  return n;
}

}  // namespace topology
