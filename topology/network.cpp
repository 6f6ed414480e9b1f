// topology/network.cpp: building a validated topology on kernels, and describing it.
#include "topology/topology.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <set>
#include <string_view>
#include <unordered_map>

namespace topology {

// ---- building -------------------------------------------------------------------------------

csp::ChannelCore* Context::channel(const std::string& port, bool input) const {
  auto it = ports_.find(port);
  if (it == ports_.end()) {
    throw Error(spec_->where, fmt::format("process '{}': no {} port '{}' in its type (a registry bug)", spec_->name,
                                          input ? "input" : "output", port));
  }
  return it->second;
}

// Parameters were checked against the type's declarations when the file was loaded;
// reading one the type does not declare, or as another kind, is a bug of the type.
const toml::node* Context::param(const std::string& key, ParamDecl::Kind kind) const {
  const auto& decls = type_->params;
  const auto d = std::find_if(decls.begin(), decls.end(), [&](const ParamDecl& p) { return p.name == key; });
  if (d == decls.end() || d->kind != kind) {
    throw std::logic_error(fmt::format("process type '{}' reads parameter '{}', which it does not declare as such (a registry bug)",
                                       type_->name, key));
  }
  return spec_->params.get(key);
}

double Context::number(const std::string& key, double fallback) const {
  const toml::node* n = param(key, ParamDecl::Kind::number);
  return n ? n->value<double>().value() : fallback;
}

std::int64_t Context::integer(const std::string& key, std::int64_t fallback) const {
  const toml::node* n = param(key, ParamDecl::Kind::integer);
  return n ? n->value<std::int64_t>().value() : fallback;
}

bool Context::flag(const std::string& key, bool fallback) const {
  const toml::node* n = param(key, ParamDecl::Kind::flag);
  return n ? n->value<bool>().value() : fallback;
}

Network::Network(csp::Kernel& k, const Topology& t, const Registry& r, void* user)
    : Network([&k](const std::string&) -> csp::Kernel& { return k; }, t, r, user) {}

Network::Network(const std::function<csp::Kernel&(const std::string&)>& kernel_of, const Topology& t,
                 const Registry& r, void* user) {
  std::map<std::string, csp::Kernel*> kernels;
  for (const auto& p : t.processors) {
    csp::Kernel& k = kernel_of(p.id);
    kernels[p.id] = &k;
    k.add_processor(p.id, kind_of(p.kind));
  }
  auto processor = [&](const std::string& id) -> csp::Processor& { return kernels.at(id)->processor(id); };
  std::map<std::pair<std::string, std::string>, csp::Link*> between;
  for (const auto& l : t.links) {
    // A link between kernels belongs to the first; each direction is used by one side only.
    csp::Link& link = kernels.at(l.a)->connect(processor(l.a), l.port_a, processor(l.b), l.port_b, l.params);
    between.try_emplace({l.a, l.b}, &link);
    between.try_emplace({l.b, l.a}, &link);
  }
  std::map<std::string, const ProcessSpec*> by_name;
  for (const auto& p : t.processes) by_name[p.name] = &p;
  std::map<std::string, Context> contexts;
  for (const auto& p : t.processes) {
    Context& c = contexts[p.name];
    c.spec_ = &p;
    c.type_ = r.find(p.type);
    c.user_ = user;
  }
  for (const auto& c : t.channels) {
    const ProcessSpec& from = *by_name.at(c.from_process);
    const ProcessSpec& to = *by_name.at(c.to_process);
    const PortDecl* decl = nullptr;
    for (const auto& d : r.find(from.type)->ports) {
      if (d.name == c.from_port) decl = &d;
    }
    const MessageType& m = *decl->type;
    const std::string name = fmt::format("{}.{}->{}.{}", c.from_process, c.from_port, c.to_process, c.to_port);
    const std::vector<std::string>& hops = c.route;  // found by the loader
    csp::ChannelCore* first = nullptr;
    csp::ChannelCore* last = nullptr;
    for (std::size_t i = 0; i + 1 < hops.size() || (hops.size() == 1 && i == 0); ++i) {
      csp::Link* link = nullptr;
      if (hops.size() > 1) {
        auto it = between.find({hops[i], hops[i + 1]});
        link = it == between.end() ? nullptr : it->second;
      }
      channels_.push_back(m.make_channel(i == 0 ? name : fmt::format("{}#{}", name, i), link));
      csp::ChannelCore* ch = channels_.back().get();
      const std::string& writer = hops[i];
      const std::string& reader = hops.size() > 1 ? hops[i + 1] : to.processor;
      ch->set_kernels(kernels.at(writer), kernels.at(reader));
      if (last) {  // a store-and-forward hop on processor hops[i]
        kernels.at(hops[i])->spawn(processor(hops[i]), m.forward(last, ch).at(csp::Priority::high),
                                   fmt::format("forward {} on {}", name, hops[i]));
        ++processes_;
      }
      if (!first) first = ch;
      last = ch;
      if (hops.size() == 1) break;
    }
    if (c.buffer != ChannelSpec::Buffer::none) {
      channels_.push_back(m.make_channel(name + " (buffered)", nullptr));
      csp::ChannelCore* out = channels_.back().get();
      csp::Process b = c.buffer == ChannelSpec::Buffer::overwrite ? m.overwrite(last, out)
                       : c.buffer == ChannelSpec::Buffer::latest  ? m.latest(last, out)
                                                                  : m.fifo(last, out, c.capacity);
      kernels.at(to.processor)->spawn(processor(to.processor), std::move(b).at(csp::Priority::high), fmt::format("buffer {}", name));
      ++processes_;
      last = out;
    }
    contexts[c.from_process].ports_[c.from_port] = first;
    contexts[c.to_process].ports_[c.to_port] = last;
  }
  for (const auto& p : t.processes) {
    Context& c = contexts[p.name];
    csp::Kernel& k = *kernels.at(p.processor);
    k.spawn(processor(p.processor), r.find(p.type)->make(c).at(p.priority), p.name);
    ++processes_;
  }
}

std::string summary(const Topology& t) {
  std::string s = fmt::format("{}: {} processors, {} links, {} processes, {} channels, routing {}\n",
                              shown(t.name.empty() ? t.file : t.name), t.processors.size(), t.links.size(), t.processes.size(),
                              t.channels.size(), t.strict_routing ? "strict" : "store-and-forward");
  // Each processor's links and processes, gathered in one pass (a network may have 100,000).
  std::unordered_map<std::string_view, std::vector<std::string>> links, procs;
  for (const auto& l : t.links) {
    links[l.a].push_back(fmt::format("{}->{}:{}", l.port_a, shown(l.b), l.port_b));
    links[l.b].push_back(fmt::format("{}->{}:{}", l.port_b, shown(l.a), l.port_a));
  }
  for (const auto& q : t.processes) procs[q.processor].push_back(q.name);
  for (const auto& p : t.processors) {
    s += fmt::format("  {:<6} {:<5} links [{}]  processes [{}]\n", shown(p.id), p.kind, join(links[p.id]), join(procs[p.id]));
  }
  return s;
}

std::string dot(const Topology& t, const Registry&) {
  std::string s = fmt::format("// {}: processors, their links and the processes placed on them\ngraph network {{\n", t.name);
  s += "  graph [rankdir=LR, fontname=\"Helvetica\"];\n  node [shape=record, fontname=\"Helvetica\", fontsize=10];\n";
  std::unordered_map<std::string_view, std::string> procs_on;
  for (const auto& q : t.processes) procs_on[q.processor] += "\\n" + q.name;
  for (const auto& p : t.processors) {
    const std::string& procs = procs_on[p.id];
    s += fmt::format("  \"{}\" [label=\"{{{} ({})|{}}}\"{}];\n", p.id, p.id, p.kind, procs.empty() ? "" : procs.substr(2),
                     p.kind == "host" ? ", style=dashed" : "");
  }
  for (const auto& l : t.links) {
    s += fmt::format("  \"{}\" -- \"{}\" [taillabel=\"{}\", headlabel=\"{}\", fontsize=8];\n", l.a, l.b, l.port_a, l.port_b);
  }
  // Channels that take no link: the cameras' pixel buses and the motors' interfaces.
  std::map<std::string, const ProcessSpec*> by_name;
  for (const auto& p : t.processes) by_name[p.name] = &p;
  std::set<std::pair<std::string, std::string>> bus;
  for (const auto& c : t.channels) {
    const std::string& a = by_name.at(c.from_process)->processor;
    const std::string& b = by_name.at(c.to_process)->processor;
    if (c.bus && !bus.count({b, a})) bus.insert({a, b});
  }
  for (const auto& [a, b] : bus) s += fmt::format("  \"{}\" -- \"{}\" [style=dotted, color=gray40];\n", a, b);
  s += "}\n";
  return s;
}

}  // namespace topology
