// topology/hosts.cpp: the [[host]] tables of a distributed network, and --address.
#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <set>

#include "topology/reading.hpp"

namespace topology {

namespace {

// An IPv4 address as a dotted quad: four numbers 0 to 255, plain digits, no leading zero
// (inet_aton would read "010" as octal).
bool ipv4(std::string_view s) {
  for (int part = 0; part < 4; ++part) {
    const auto dot = s.find('.');
    if ((part < 3) == (dot == std::string_view::npos)) return false;
    const std::string_view n = s.substr(0, dot);
    const std::optional<long> v = digits(n, 3);
    if (!v || *v > 255 || (n.size() > 1 && n[0] == '0')) return false;
    s = part < 3 ? s.substr(dot + 1) : std::string_view{};
  }
  return true;
}

// A host's name goes into DDS names and command lines: letters, digits, '_' and '-'.
bool identifier(std::string_view s) {
  constexpr std::size_t kMostChars = 64;
  return !s.empty() && s.size() <= kMostChars && std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
  });
}

// A network interface's name as Linux allows it (IFNAMSIZ), or an address Cyclone takes
// in its place: 1 to 15 printable characters, no '/' or space.
bool interface_name(std::string_view s) {
  return !s.empty() && s.size() <= 15 && std::all_of(s.begin(), s.end(), [](char c) { return c > ' ' && c < 127 && c != '/'; });
}

}  // namespace

// Two hosts whose Cyclone participants would take the same ports, in file order; the
// message says which ports.
std::optional<std::string> port_clash(const Topology& t) {
  for (std::size_t j = 0; j < t.hosts.size(); ++j) {
    for (std::size_t i = 0; i < j; ++i) {
      const HostSpec& a = t.hosts[i];
      const HostSpec& b = t.hosts[j];
      if (a.address != b.address || a.participant != b.participant) continue;
      const auto [p, q] = cyclone_ports(t.domain, a.participant);
      return fmt::format("hosts '{}' and '{}' both at {} with participant index {} (Cyclone's ports {} and {} for domain {}); "
                         "valid: a different address or participant index (0 to {}) for one of them",
                         a.name, b.name, a.address, a.participant, p, q, t.domain, kMaxParticipant);
    }
  }
  return std::nullopt;
}

// The [[host]] tables: names, addresses, interfaces, participant indices (by default
// the host's place in the file), each checked; then no two on the same ports.
std::vector<HostSpec> hosts(toml::table& root, const Topology& t) {
  const std::string& file = t.file;
  std::vector<HostSpec> out;
  for (const toml::table* h : tables(root, "host", file, {"name", "address", "interface", "participant"})) {
    HostSpec s;
    s.where = where(file, h->source());
    s.name = name(*h, "name", file, "host");
    const Where nw = where(file, h->get("name")->source());
    if (!identifier(s.name)) {
      throw Error(nw, fmt::format("host '{}': a host's name is 1 to 64 letters, digits, '_' or '-'", shown(s.name)));
    }
    for (const HostSpec& o : out) {
      if (o.name == s.name) throw Error(nw, fmt::format("host '{}' is defined twice; first at {}", s.name, o.where.str()));
    }
    const std::string what = fmt::format("host '{}'", s.name);
    s.address = text(*h, "address", file, what, "127.0.0.1");
    if (!ipv4(s.address)) {
      throw Error(where(file, h->get("address")->source()),
                  fmt::format("{}: address \"{}\" is not an IPv4 address; valid: a dotted quad like 127.0.0.1", what, shown(s.address)));
    }
    s.interface = text(*h, "interface", file, what, "");
    if (h->get("interface") && !interface_name(s.interface)) {
      throw Error(where(file, h->get("interface")->source()),
                  fmt::format("{}: interface \"{}\" is not a network interface's name; valid: 1 to 15 characters, "
                              "no '/' or space, like \"lo\" or \"eth0\"",
                              what, shown(s.interface)));
    }
    const int index = static_cast<int>(out.size());
    if (!h->get("participant") && index > kMaxParticipant) {
      throw Error(s.where, fmt::format("{}: its place in the file, {}, is past the most participant index, {}; give it a "
                                       "'participant' from 0 to {}",
                                       what, index, kMaxParticipant, kMaxParticipant));
    }
    s.participant = whole(*h, "participant", index, 0, kMaxParticipant, file, what);
    out.push_back(s);
  }
  return out;
}

// [security] dir = "secrets/": the credentials' directory (`patchpanel certs`), a path
// from the file's own directory unless absolute. Only a file with hosts has a network
// to secure.
std::string security(toml::table& root, const Topology& t) {
  const toml::table* s = root["security"].as_table();
  if (!s) return "";
  const std::string& file = t.file;
  check_keys(*s, {"dir"}, file, "[security]");
  if (t.hosts.empty()) {
    throw Error(where(file, s->source()), "[security] in a file without [[host]] tables: a network in one process has "
                                          "nothing to secure; valid: add [[host]] tables, or remove [security]");
  }
  if (!s->get("dir")) {
    throw Error(where(file, s->source()), "security: no 'dir'; expected the directory `patchpanel certs` made, like "
                                          "dir = \"secrets/\"");
  }
  const std::string dir = text(*s, "dir", file, "security", "");
  if (dir.empty()) {
    throw Error(where(file, s->get("dir")->source()), "security: 'dir' is empty; expected the directory `patchpanel certs` "
                                                      "made, like dir = \"secrets/\"");
  }
  const std::filesystem::path p(dir);
  return p.is_absolute() ? dir : (std::filesystem::path(file).parent_path() / p).string();
}

void set_addresses(Topology& t, const std::vector<std::string>& assignments) {
  std::vector<HostSpec> hosts = t.hosts;  // the topology changes only if every assignment is good
  std::set<std::string> given;
  for (const std::string& a : assignments) {
    const std::string option = fmt::format("--address \"{}\"", shown(a));
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == a.size()) {
      throw Error(fmt::format("{}: expected HOST=ADDRESS, like vision=192.0.2.7", option));
    }
    const std::string host = a.substr(0, eq);
    const std::string address = a.substr(eq + 1);
    const auto h = std::find_if(hosts.begin(), hosts.end(), [&](const HostSpec& s) { return s.name == host; });
    if (h == hosts.end()) {
      std::vector<std::string> known;
      for (const HostSpec& s : hosts) known.push_back(s.name);
      throw Error(fmt::format("{}: unknown host '{}'; known: {}", option, shown(host), join(known)));
    }
    if (!given.insert(host).second) throw Error(fmt::format("{}: host '{}' is given an address twice", option, host));
    if (!ipv4(address)) {
      throw Error(fmt::format("{}: \"{}\" is not an IPv4 address; valid: a dotted quad like 192.0.2.7", option, shown(address)));
    }
    h->address = address;
  }
  std::swap(hosts, t.hosts);
  if (const auto clash = port_clash(t)) {
    std::swap(hosts, t.hosts);
    throw Error("--address: " + *clash);
  }
}

}  // namespace topology
