// topology/settings.cpp: `--set PATH=VALUE`, a value of a topology file changed from the
// command line before the file is validated.
//
// A setting edits the parsed TOML, not the text: the loader then checks the edited file
// exactly as it checks any file, and a value that came from the command line carries the
// setting as its place ("--set 'link[00:0-20:0].latency_us=-5': link ...: ..."). A path
// that names nothing is refused here, listing what exists.
#include <fmt/format.h>

#include <algorithm>
#include <sstream>

#include "topology/reading.hpp"

namespace topology {

namespace {

constexpr const char* kPaths =
    "a path is link[A-B].KEY, processor[ID].KEY, kind[NAME].KEY, process[NAME].KEY, channel[FROM->TO].KEY, "
    "scenario.KEY or network.KEY";

// The string field `key` of a raw table, or `fallback`.
std::string raw(const toml::table& t, const char* key, const std::string& fallback = "") {
  const auto* v = t.get_as<std::string>(key);
  return v ? v->get() : fallback;
}

// The tables of an array of tables as the file holds them (not yet checked).
std::vector<toml::table*> entries(toml::table& root, const char* key) {
  std::vector<toml::table*> out;
  if (toml::array* a = root[key].as_array()) {
    for (toml::node& e : *a) {
      if (toml::table* t = e.as_table()) out.push_back(t);
    }
  }
  return out;
}

// The names the entries of `key` go by, for "known: ..." (join() lists the first 20 and
// counts the rest).
std::string listed(const std::vector<std::string>& names) { return names.empty() ? "none" : join(names); }

std::string link_label(const toml::table& l) { return raw(l, "a") + "-" + raw(l, "b"); }

// The table of an array of tables whose label is `wanted` (`label` gives one's label, or
// several: a link answers to both directions); Error listing every label otherwise.
toml::table& select(toml::table& root, const char* key, const std::string& wanted, const std::string& what,
                    const std::function<std::vector<std::string>(const toml::table&)>& labels, const std::string& place) {
  std::vector<std::string> known;
  for (toml::table* t : entries(root, key)) {
    const std::vector<std::string> l = labels(*t);
    if (std::find(l.begin(), l.end(), wanted) != l.end()) return *t;
    known.push_back(l.front());
  }
  throw Error(fmt::format("{}: no {} '{}'; {}: {}", place, what, shown(wanted), what == "process" ? "processes" : what + "s",
                          listed(known)));
}

// The value of a setting as TOML reads it (a number, true/false, an array), or else as
// a string; either way carrying the setting as its place.
toml::table value_node(const std::string& value, const std::string& place) {
  try {
    toml::table t = toml::parse("v = " + value, place);
    if (t.size() == 1 && t.get("v")) return t;
  } catch (const toml::parse_error&) {
  }
  std::ostringstream quoted;
  quoted << toml::value<std::string>(value);
  return toml::parse("v = " + quoted.str(), place);
}

// The table `dotted` names below `t` (a.b.c: t.a.b, the last part the key), made if it
// is absent; Error if a part is a value, not a table.
toml::table& parent_of(toml::table& t, std::vector<std::string>& parts, const std::string& place) {
  toml::table* at = &t;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    toml::node* n = at->get(parts[i]);
    if (!n) {
      toml::table made = value_node("{}", place);  // a table whose place is the setting
      toml::key key(parts[i], toml::source_region{{1, 1}, {1, 1}, std::make_shared<const std::string>(place)});
      made.get("v")->visit([&](auto& x) { at->insert_or_assign(std::move(key), std::move(x)); });
      n = at->get(parts[i]);
    }
    if (!n->is_table()) throw Error(fmt::format("{}: '{}' holds {}, not a table of values", place, shown(parts[i]), found(*n)));
    at = n->as_table();
  }
  return *at;
}

// Processor `p`'s own kind: a copy of its kind (declared, or the built-in t800) named
// "KIND@ID", so that its speed can change without changing any other processor's.
toml::table& own_kind(toml::table& root, toml::table& p, const std::string& id, const std::string& place) {
  const std::string kind = raw(p, "kind", "t800");
  const std::string own = kind.find('@') == std::string::npos ? kind + "@" + id : kind;
  for (toml::table* k : entries(root, "kind")) {
    if (raw(*k, "name") == own) return *k;
  }
  if (kind == "host") {
    throw Error(fmt::format("{}: processor '{}' is of kind host, which has no speed to change (a workstation's)", place,
                            shown(id)));
  }
  toml::table copy{{"name", own}, {"mips", 10.0}, {"mflops", 1.5}, {"links", 4}};
  for (toml::table* k : entries(root, "kind")) {
    if (raw(*k, "name") != kind) continue;
    for (const char* key : {"mips", "mflops", "links"}) {
      if (const toml::node* n = k->get(key)) copy.insert_or_assign(key, *n);
    }
  }
  if (!root.get("kind")) root.insert_or_assign("kind", toml::array{});
  toml::array* kinds = root["kind"].as_array();
  if (!kinds) throw Error(fmt::format("{}: 'kind' must be an array of tables ([[kind]])", place));
  kinds->push_back(std::move(copy));
  p.insert_or_assign("kind", own);
  return *kinds->back().as_table();
}

}  // namespace

Setting setting(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == assignment.size()) {
    throw Error(fmt::format("--set '{}': expected PATH=VALUE; {}", shown(assignment), kPaths));
  }
  return {assignment.substr(0, eq), assignment.substr(eq + 1)};
}

void apply(toml::table& root, const Setting& s) {
  const std::string place = fmt::format("--set '{}'", shown(s.text()));
  // The selector: section[label] or section, then the dotted key below it.
  std::string section = s.path, label, rest;
  const auto open = s.path.find('[');
  const auto dot = s.path.find('.');
  if (open != std::string::npos && (dot == std::string::npos || open < dot)) {
    const auto close = s.path.find(']', open);
    if (close == std::string::npos || close + 1 >= s.path.size() || s.path[close + 1] != '.') {
      throw Error(fmt::format("{}: expected SECTION[NAME].KEY; {}", place, kPaths));
    }
    section = s.path.substr(0, open);
    label = s.path.substr(open + 1, close - open - 1);
    rest = s.path.substr(close + 2);
  } else if (dot != std::string::npos) {
    section = s.path.substr(0, dot);
    rest = s.path.substr(dot + 1);
  } else {
    throw Error(fmt::format("{}: '{}' names no value; {}", place, shown(s.path), kPaths));
  }
  std::vector<std::string> parts;
  for (std::size_t at = 0;;) {
    const auto next = rest.find('.', at);
    parts.push_back(rest.substr(at, next == std::string::npos ? std::string::npos : next - at));
    if (parts.back().empty()) throw Error(fmt::format("{}: an empty key in '{}'", place, shown(s.path)));
    if (next == std::string::npos) break;
    at = next + 1;
  }
  const bool selected = open != std::string::npos && (dot == std::string::npos || open < dot);
  const bool wants_label = section == "link" || section == "processor" || section == "kind" || section == "process" ||
                           section == "channel";
  if (wants_label != selected || (!wants_label && section != "scenario" && section != "network")) {
    throw Error(fmt::format("{}: '{}' names nothing; {}", place, shown(s.path), kPaths));
  }

  toml::table* target = nullptr;
  if (section == "link") {
    target = &select(root, "link", label, "link", [](const toml::table& l) {
      return std::vector<std::string>{link_label(l), raw(l, "b") + "-" + raw(l, "a")};
    }, place);
  } else if (section == "processor") {
    toml::table& p = select(root, "processor", label, "processor", [](const toml::table& t) {
      return std::vector<std::string>{raw(t, "id")};
    }, place);
    const bool speed = parts.size() == 1 && (parts[0] == "mips" || parts[0] == "mflops" || parts[0] == "links");
    target = speed ? &own_kind(root, p, label, place) : &p;
  } else if (section == "kind") {
    if (label == "t800" || label == "host") {
      throw Error(fmt::format("{}: kind '{}' is built in; declare a [[kind]] of your own, or set processor[ID].{} for one "
                              "processor", place, label, parts.back()));
    }
    target = &select(root, "kind", label, "kind", [](const toml::table& t) { return std::vector<std::string>{raw(t, "name")}; },
                     place);
  } else if (section == "process") {
    toml::table& p = select(root, "process", label, "process", [](const toml::table& t) {
      return std::vector<std::string>{raw(t, "name")};
    }, place);
    // A process's own keys, or else one of its type's parameters.
    static const std::vector<std::string> own = {"name", "type", "processor", "priority", "params"};
    if (std::find(own.begin(), own.end(), parts.front()) != own.end()) {
      target = &p;
    } else {
      if (!p.get("params")) p.insert_or_assign("params", toml::table{});
      target = p["params"].as_table();
      if (!target) throw Error(fmt::format("{}: process '{}': params is not a table", place, shown(label)));
    }
  } else if (section == "channel") {
    target = &select(root, "channel", label, "channel", [](const toml::table& t) {
      return std::vector<std::string>{raw(t, "from") + "->" + raw(t, "to")};
    }, place);
  } else {
    if (!root.get(section)) root.insert_or_assign(section, toml::table{});
    target = root[section].as_table();
    if (!target) throw Error(fmt::format("{}: '{}' is not a table ([{}])", place, section, section));
  }
  toml::table& at = parent_of(*target, parts, place);
  // The value's node moves in: a move keeps its place (the setting), a copy would not.
  toml::table v = value_node(s.value, place);
  toml::node& n = *v.get("v");
  toml::key key(parts.back(), toml::source_region{{1, 1}, {1, 1}, std::make_shared<const std::string>(place)});
  n.visit([&](auto& x) { at.insert_or_assign(std::move(key), std::move(x)); });
}

}  // namespace topology
