// topology/topology.cpp: parsing and validation of topology files (building: network.cpp).
#include "topology/topology.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

namespace topology {

namespace {

Where where(const std::string& file, const toml::source_region& s) {
  return {file, static_cast<int>(s.begin.line), static_cast<int>(s.begin.column)};
}

// Reads the tables of an array-of-tables key ([[processor]] and the like).
std::vector<const toml::table*> tables(const toml::table& root, const char* key, const std::string& file) {
  std::vector<const toml::table*> out;
  const toml::node* n = root.get(key);
  if (!n) return out;
  const toml::array* a = n->as_array();
  if (!a) throw Error(where(file, n->source()), fmt::format("'{}' must be an array of tables ([[{}]])", key, key));
  for (const toml::node& e : *a) {
    if (!e.is_table()) throw Error(where(file, e.source()), fmt::format("each '{}' entry must be a table", key));
    out.push_back(e.as_table());
  }
  return out;
}

// A required or optional string field, with a clear message when it is the wrong type.
std::string text(const toml::table& t, const char* key, const std::string& file, const std::string& what,
                 const char* fallback = nullptr) {
  const toml::node* n = t.get(key);
  if (!n) {
    if (fallback) return fallback;
    throw Error(where(file, t.source()), fmt::format("{} needs '{}' (a string)", what, key));
  }
  if (!n->is_string()) throw Error(where(file, n->source()), fmt::format("{}: '{}' must be a string", what, key));
  return n->as_string()->get();
}

double num(const toml::table& t, const char* key, double fallback, double lo, const std::string& file,
           const std::string& what) {
  const toml::node* n = t.get(key);
  if (!n) return fallback;
  const auto v = n->value<double>();
  if (!v) throw Error(where(file, n->source()), fmt::format("{}: '{}' must be a number", what, key));
  if (*v < lo) throw Error(where(file, n->source()), fmt::format("{}: '{}' = {} is out of range; valid: >= {}", what, key, *v, lo));
  return *v;
}

const std::set<std::string> kKinds = {"t800", "host"};

// "proc:port" for a link end, or "proc.port" for a channel end.
std::pair<std::string, std::string> split(const std::string& s, char sep, const Where& w, const std::string& what,
                                          const std::string& example) {
  const auto i = s.rfind(sep);
  if (i == std::string::npos || i == 0 || i + 1 == s.size()) {
    throw Error(w, fmt::format("{}: expected '{}' like \"{}\", found \"{}\"", what, sep == ':' ? "processor:link" : "process.port", example, s));
  }
  return {s.substr(0, i), s.substr(i + 1)};
}

}  // namespace

csp::ProcessorKind kind_of(const std::string& k) {
  return k == "host" ? csp::ProcessorKind::host() : csp::ProcessorKind::t800();
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s.empty() ? "(none)" : s;
}

std::string Registry::names() const {
  std::vector<std::string> v;
  for (const auto& [n, t] : types_) v.push_back(n);
  return join(v);
}

Topology load(const std::string& path, const Registry& registry) {
  std::ifstream f(path);
  if (!f) throw Error({path, 1, 1}, "cannot open the topology file");
  std::stringstream ss;
  ss << f.rdbuf();
  return parse(ss.str(), path, registry);
}

Topology parse(const std::string& source, const std::string& file, const Registry& registry) {
  toml::table root;
  try {
    root = toml::parse(source, file);
  } catch (const toml::parse_error& e) {
    throw Error(where(file, e.source()), fmt::format("syntax error: {}", e.description()));
  }
  Topology t;
  t.file = file;
  for (const auto& [key, node] : root) {
    static const std::set<std::string> known = {"network", "processor", "link", "process", "channel", "scenario", "hosts"};
    if (!known.count(std::string(key.str()))) {
      throw Error(where(file, key.source()), fmt::format("unknown section '{}'; valid: channel, hosts, link, network, process, processor, scenario", key.str()));
    }
  }
  if (const toml::table* n = root["network"].as_table()) {
    t.name = text(*n, "name", file, "network", "");
    const std::string routing = text(*n, "routing", file, "network", "strict");
    if (routing != "strict" && routing != "store-and-forward") {
      throw Error(where(file, n->get("routing")->source()),
                  fmt::format("network: routing \"{}\" is not known; valid: strict, store-and-forward", routing));
    }
    t.strict_routing = routing == "strict";
  }

  // Processors.
  std::map<std::string, const ProcessorSpec*> procs;
  for (const toml::table* p : tables(root, "processor", file)) {
    ProcessorSpec s{text(*p, "id", file, "processor"), text(*p, "kind", file, "processor", "t800"),
                    text(*p, "host", file, "processor", "local"), where(file, p->source())};
    if (!kKinds.count(s.kind)) {
      throw Error(where(file, p->get("kind")->source()), fmt::format("processor '{}': kind \"{}\" is not known; valid: host, t800", s.id, s.kind));
    }
    t.processors.push_back(s);
  }
  for (const auto& p : t.processors) {
    if (!procs.emplace(p.id, &p).second) throw Error(p.where, fmt::format("processor '{}' is defined twice", p.id));
  }
  std::vector<std::string> proc_ids;
  for (const auto& p : t.processors) proc_ids.push_back(p.id);
  auto processor = [&](const std::string& id, const Where& w, const std::string& what) -> const ProcessorSpec& {
    auto it = procs.find(id);
    if (it == procs.end()) throw Error(w, fmt::format("{} unknown processor '{}'; known: {}", what, id, join(proc_ids)));
    return *it->second;
  };

  // Links.
  std::map<std::pair<std::string, int>, const toml::table*> used;
  for (const toml::table* l : tables(root, "link", file)) {
    const Where w = where(file, l->source());
    LinkSpec s;
    s.where = w;
    int* ports[2] = {&s.port_a, &s.port_b};
    std::string* ids[2] = {&s.a, &s.b};
    const char* keys[2] = {"a", "b"};
    for (int i = 0; i < 2; ++i) {
      const std::string end = text(*l, keys[i], file, "link");
      const Where ew = where(file, l->get(keys[i])->source());
      auto [id, port] = split(end, ':', ew, "link end", "00:2");
      const ProcessorSpec& p = processor(id, ew, "link to");
      char* rest = nullptr;
      const long n = std::strtol(port.c_str(), &rest, 10);
      const int max = kind_of(p.kind).max_links;
      if (*rest || n < 0 || n >= max) {
        throw Error(ew, fmt::format("link {}: processor '{}' ({}) has {} links, numbered 0 to {}; found link \"{}\"", end, id,
                                    p.kind, max, max - 1, port));
      }
      if (!used.emplace(std::pair{id, static_cast<int>(n)}, l).second) {
        throw Error(ew, fmt::format("link {}: link {} of processor '{}' is already connected", end, n, id));
      }
      *ids[i] = id;
      *ports[i] = static_cast<int>(n);
    }
    const std::string what = fmt::format("link {}:{}-{}:{}", s.a, s.port_a, s.b, s.port_b);
    s.params.bitrate_bps = num(*l, "bitrate_mbps", 20, 1e-6, file, what) * 1e6;
    s.params.latency_ns = static_cast<csp::Time>(num(*l, "latency_us", 0, 0, file, what) * 1e3);
    s.params.jitter_ns = static_cast<csp::Time>(num(*l, "jitter_us", 0, 0, file, what) * 1e3);
    s.params.overhead_ns = static_cast<csp::Time>(num(*l, "overhead_us", 0, 0, file, what) * 1e3);
    if (s.a == s.b) throw Error(w, fmt::format("{}: a link needs two different processors", what));
    t.links.push_back(s);
  }

  // Processes.
  std::map<std::string, const ProcessSpec*> by_name;
  for (const toml::table* p : tables(root, "process", file)) {
    ProcessSpec s;
    s.where = where(file, p->source());
    s.name = text(*p, "name", file, "process");
    s.type = text(*p, "type", file, "process '" + s.name + "'");
    s.processor = text(*p, "processor", file, "process '" + s.name + "'");
    const std::string prio = text(*p, "priority", file, "process '" + s.name + "'", "low");
    if (!registry.find(s.type)) {
      throw Error(where(file, p->get("type")->source()),
                  fmt::format("process '{}' has unknown type '{}'; known: {}", s.name, s.type, registry.names()));
    }
    processor(s.processor, where(file, p->get("processor")->source()), fmt::format("process '{}' placed on", s.name));
    if (prio != "high" && prio != "low") {
      throw Error(where(file, p->get("priority")->source()),
                  fmt::format("process '{}': priority \"{}\" is not known; valid: high, low", s.name, prio));
    }
    s.priority = prio == "high" ? csp::Priority::high : csp::Priority::low;
    if (const toml::node* params = p->get("params")) {
      if (!params->is_table()) throw Error(where(file, params->source()), fmt::format("process '{}': params must be a table", s.name));
      s.params = *params->as_table();
      s.params_where = where(file, params->source());
      for (const auto& [key, value] : *params->as_table()) s.param_where[std::string(key.str())] = where(file, value.source());
    } else {
      s.params_where = s.where;
    }
    t.processes.push_back(std::move(s));
  }
  for (const auto& p : t.processes) {
    if (!by_name.emplace(p.name, &p).second) throw Error(p.where, fmt::format("process '{}' is defined twice", p.name));
  }
  std::vector<std::string> process_names;
  for (const auto& p : t.processes) process_names.push_back(p.name);

  // Channels.
  std::map<std::pair<std::string, std::string>, Where> wired;
  for (const toml::table* c : tables(root, "channel", file)) {
    ChannelSpec s;
    s.where = where(file, c->source());
    const PortDecl* ends[2] = {nullptr, nullptr};
    std::string* names[2][2] = {{&s.from_process, &s.from_port}, {&s.to_process, &s.to_port}};
    const char* keys[2] = {"from", "to"};
    for (int i = 0; i < 2; ++i) {
      const std::string end = text(*c, keys[i], file, "channel");
      const Where ew = where(file, c->get(keys[i])->source());
      auto [proc, port] = split(end, '.', ew, fmt::format("channel '{}'", keys[i]), "pixel20.centroid");
      auto it = by_name.find(proc);
      if (it == by_name.end()) {
        throw Error(ew, fmt::format("channel {} unknown process '{}'; known: {}", i == 0 ? "from" : "to", proc, join(process_names)));
      }
      const ProcessType& type = *registry.find(it->second->type);
      std::vector<std::string> valid;
      for (const PortDecl& d : type.ports) {
        if (d.input == (i == 1)) valid.push_back(d.name);
        if (d.name == port) ends[i] = &d;
      }
      if (!ends[i] || ends[i]->input != (i == 1)) {
        throw Error(ew, fmt::format("process '{}' (type {}) has no {} port '{}'; its {}s: {}", proc, type.name,
                                    i == 0 ? "output" : "input", port, i == 0 ? "output" : "input", join(valid)));
      }
      auto [w, fresh] = wired.emplace(std::pair{proc, port}, ew);
      if (!fresh) throw Error(ew, fmt::format("port {}.{} is wired twice; first at {}", proc, port, w->second.str()));
      *names[i][0] = proc;
      *names[i][1] = port;
    }
    if (ends[0]->type != ends[1]->type) {
      throw Error(s.where, fmt::format("port type mismatch: {}.{} sends {} but {}.{} takes {}", s.from_process, s.from_port,
                                       ends[0]->type->name, s.to_process, s.to_port, ends[1]->type->name));
    }
    const std::string buffer = text(*c, "buffer", file, "channel", "none");
    if (buffer == "overwrite") {
      s.buffer = ChannelSpec::Buffer::overwrite;
    } else if (buffer == "latest") {
      s.buffer = ChannelSpec::Buffer::latest;
    } else if (buffer.rfind("fifo:", 0) == 0) {
      s.buffer = ChannelSpec::Buffer::fifo;
      s.capacity = static_cast<std::size_t>(std::max(0l, std::strtol(buffer.c_str() + 5, nullptr, 10)));
      if (s.capacity < 1) throw Error(where(file, c->get("buffer")->source()), fmt::format("channel buffer \"{}\": a FIFO needs a size >= 1, like \"fifo:4\"", buffer));
    } else if (buffer != "none") {
      throw Error(where(file, c->get("buffer")->source()),
                  fmt::format("channel buffer \"{}\" is not known; valid: none, overwrite, latest, fifo:N", buffer));
    }
    const std::string via = text(*c, "via", file, "channel", "link");
    if (via != "link" && via != "bus") {
      throw Error(where(file, c->get("via")->source()), fmt::format("channel via \"{}\" is not known; valid: link, bus", via));
    }
    s.bus = via == "bus";
    t.channels.push_back(s);
  }
  // Every port wired exactly once.
  for (const auto& p : t.processes) {
    for (const PortDecl& d : registry.find(p.type)->ports) {
      if (!wired.count({p.name, d.name})) {
        throw Error(p.where, fmt::format("process '{}' port '{}' ({} {}) is not wired to any channel", p.name, d.name,
                                         d.input ? "input" : "output", d.type->name));
      }
    }
  }
  // Routes: processors on different ends need a link, or a path when routing allows.
  std::map<std::string, std::vector<std::string>> neighbours;
  for (const auto& l : t.links) {
    neighbours[l.a].push_back(l.b);
    neighbours[l.b].push_back(l.a);
  }
  for (const auto& c : t.channels) {
    const std::string& a = by_name.at(c.from_process)->processor;
    const std::string& b = by_name.at(c.to_process)->processor;
    if (a == b || c.bus) continue;
    const auto& n = neighbours[a];
    if (!t.strict_routing && n.empty()) {
      throw Error(c.where, fmt::format("channel {}.{} -> {}.{}: processor '{}' has no links, so nothing can route it; "
                                       "valid: a link, or via = \"bus\" for a hardware path",
                                       c.from_process, c.from_port, c.to_process, c.to_port, a));
    }
    if (std::find(n.begin(), n.end(), b) != n.end()) continue;
    if (t.strict_routing) {
      throw Error(c.where, fmt::format("channel {}.{} -> {}.{} joins processors '{}' and '{}', which no link joins, and routing is "
                                       "strict; '{}' is linked to: {}",
                                       c.from_process, c.from_port, c.to_process, c.to_port, a, b, a, join(n)));
    }
  }
  if (const toml::table* s = root["scenario"].as_table()) {
    t.scenario = *s;
    t.scenario_where = where(file, s->source());
  }
  return t;
}

}  // namespace topology
