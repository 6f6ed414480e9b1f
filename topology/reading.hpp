// topology/reading.hpp: the loader's own parts, shared by its files (not for users).
//
// Each reader checks a value's type and range and throws Error with its place in the
// file, what was expected and what was found.
#pragma once

#include <fmt/format.h>

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "topology/topology.hpp"

namespace topology {

/// The place of a TOML node in `file`.
Where where(const std::string& file, const toml::source_region& s);
/// What a value is, for "found ..." in messages.
std::string found(const toml::node& n);
/// A TOML number (integer or float) as a double; an integer past 2^53 rounded, where
/// toml++'s value<double>() gives nothing. Requires n.is_number().
inline double number_of(const toml::node& n) {
  if (const auto* i = n.as_integer()) return static_cast<double>(i->get());
  return n.as_floating_point()->get();
}
/// A TOML number as written, for messages: an integer exactly, a float as fmt shows it.
inline std::string number_text(const toml::node& n) {
  if (const auto* i = n.as_integer()) return std::to_string(i->get());
  return fmt::format("{}", n.as_floating_point()->get());
}
/// The tables of an array-of-tables key ([[processor]] and the like), each with only `keys`.
std::vector<toml::table*> tables(toml::table& root, const char* key, const std::string& file,
                                 const std::vector<std::string>& keys);
/// A required (no fallback) or optional string field.
std::string text(const toml::table& t, const char* key, const std::string& file, const std::string& what,
                 const char* fallback = nullptr);
/// A name others refer to: a string, not empty.
std::string name(const toml::table& t, const char* key, const std::string& file, const std::string& what);
/// A finite number in [lo, hi] (an integer is a number too), or `fallback` if absent.
double num(const toml::table& t, const char* key, double fallback, double lo, double hi, const std::string& file,
           const std::string& what);
/// An integer in [lo, hi], written as one, or `fallback` if absent.
int whole(const toml::table& t, const char* key, int fallback, int lo, int hi, const std::string& file,
          const std::string& what);
/// Digits only, at most `max_digits` of them: no sign, space or suffix.
std::optional<long> digits(std::string_view s, std::size_t max_digits);

/// The [[host]] tables, each checked (hosts.cpp).
std::vector<HostSpec> hosts(toml::table& root, const Topology& t);
/// The [security] table's directory, relative to the file's; "" without the table.
std::string security(toml::table& root, const Topology& t);
/// Two hosts whose Cyclone participants would take the same ports, as a message.
std::optional<std::string> port_clash(const Topology& t);

}  // namespace topology
