#include "topology/topology.hpp"

#include <doctest/doctest.h>

#include <string>

using topology::Context;

namespace {

csp::Process source(csp::Out<int> out, int n) {
  for (int i = 0; i < n; ++i) co_await out.write(i);
  out.poison();
}
csp::Process relay(csp::In<int> in, csp::Out<int> out) {
  for (;;) co_await out.write(co_await in.read() + 100);
}
csp::Process sink(csp::In<int> in, std::vector<int>* got) {
  for (;;) got->push_back(co_await in.read());
}

struct Fixture {
  topology::Registry r;
  std::vector<int> got;
  Fixture() {
    const auto* i = &r.message<int>("int");
    const auto* s = &r.message<std::string>("string");
    r.add({"source", "", {{"out", false, i}}, [](Context& c) { return source(c.out<int>("out"), static_cast<int>(c.integer("n", 3, 0, 100))); }});
    r.add({"relay", "", {{"in", true, i}, {"out", false, i}}, [](Context& c) { return relay(c.in<int>("in"), c.out<int>("out")); }});
    r.add({"sink", "", {{"in", true, i}}, [this](Context& c) { return sink(c.in<int>("in"), &got); }});
    r.add({"text_sink", "", {{"in", true, s}}, [](Context&) -> csp::Process { co_return; }});
  }
  std::string error(const std::string& text) {
    try {
      topology::parse(text, "net.toml", r);
    } catch (const topology::Error& e) {
      return e.what();
    }
    return "no error";
  }
};

// A valid three-processor chain: a -> b -> c, a and c not linked.
const std::string kHead = R"(
[network]
name = "chain"
routing = "store-and-forward"
[[processor]]
id = "a"
[[processor]]
id = "b"
[[processor]]
id = "c"
[[link]]
a = "a:0"
b = "b:0"
[[link]]
a = "b:1"
b = "c:0"
)";
const std::string kProcesses = R"(
[[process]]
name = "src"
type = "source"
processor = "a"
[[process]]
name = "dst"
type = "sink"
processor = "c"
)";

}  // namespace

TEST_CASE("a valid topology loads, routes through the processor between, and runs") {
  Fixture f;
  const auto t = topology::parse(kHead + kProcesses + R"(
[[channel]]
from = "src.out"
to = "dst.in"
buffer = "fifo:2"
)", "net.toml", f.r);
  CHECK(t.processors.size() == 3);
  csp::Kernel k;
  topology::Network net(k, t, f.r, nullptr);
  CHECK(net.channel_count() == 3);   // two hops and the buffer's output
  CHECK(net.process_count() == 4);   // source, sink, a forwarder on b, the buffer
  k.run();
  CHECK(f.got == std::vector<int>{0, 1, 2});
  CHECK(k.links()[0]->messages(0) == 3);
  CHECK(topology::summary(t).find("b      t800  links [0->a:0, 1->c:0]") != std::string::npos);
  CHECK(topology::dot(t, f.r).find("\"a\" -- \"b\"") != std::string::npos);
}

TEST_CASE("an unknown processor is named with the known ones") {
  Fixture f;
  CHECK(f.error(kHead + "[[process]]\nname = \"src\"\ntype = \"source\"\nprocessor = \"z\"\n") ==
        "net.toml:20:13: process 'src' placed on unknown processor 'z'; known: a, b, c");
}

TEST_CASE("an unknown process type is named with the known ones") {
  Fixture f;
  CHECK(f.error(kHead + "[[process]]\nname = \"src\"\ntype = \"sorce\"\nprocessor = \"a\"\n") ==
        "net.toml:19:8: process 'src' has unknown type 'sorce'; known: relay, sink, source, text_sink");
}

TEST_CASE("an unknown process or port in a channel is named with the valid ones") {
  Fixture f;
  CHECK(f.error(kHead + kProcesses + "[[channel]]\nfrom = \"scr.out\"\nto = \"dst.in\"\n") ==
        "net.toml:27:8: channel from unknown process 'scr'; known: src, dst");
  CHECK(f.error(kHead + kProcesses + "[[channel]]\nfrom = \"src.output\"\nto = \"dst.in\"\n") ==
        "net.toml:27:8: process 'src' (type source) has no output port 'output'; its outputs: out");
}

TEST_CASE("ports of different message types cannot be wired together") {
  Fixture f;
  CHECK(f.error(kHead + kProcesses + "[[process]]\nname = \"txt\"\ntype = \"text_sink\"\nprocessor = \"c\"\n"
                                     "[[channel]]\nfrom = \"src.out\"\nto = \"txt.in\"\n") ==
        "net.toml:30:1: port type mismatch: src.out sends int but txt.in takes string");
}

TEST_CASE("a port wired twice, or not at all, is an error") {
  Fixture f;
  const std::string twice = kHead + kProcesses +
                            "[[process]]\nname = \"dst2\"\ntype = \"sink\"\nprocessor = \"c\"\n"
                            "[[channel]]\nfrom = \"src.out\"\nto = \"dst.in\"\n[[channel]]\nfrom = \"src.out\"\nto = \"dst2.in\"\n";
  CHECK(f.error(twice) == "net.toml:34:8: port src.out is wired twice; first at net.toml:31:8");
  CHECK(f.error(kHead + kProcesses) == "net.toml:18:1: process 'src' port 'out' (output int) is not wired to any channel");
}

TEST_CASE("more links than the processor's kind has is an error") {
  Fixture f;
  CHECK(f.error(kHead + "[[link]]\na = \"a:4\"\nb = \"c:1\"\n") ==
        "net.toml:18:5: link a:4: processor 'a' (t800) has 4 links, numbered 0 to 3; found link \"4\"");
  CHECK(f.error(kHead + "[[link]]\na = \"a:0\"\nb = \"c:1\"\n") ==
        "net.toml:18:5: link a:0: link 0 of processor 'a' is already connected");
}

TEST_CASE("with strict routing a channel between unlinked processors is an error") {
  Fixture f;
  std::string text = kHead + kProcesses + "[[channel]]\nfrom = \"src.out\"\nto = \"dst.in\"\n";
  text.replace(text.find("store-and-forward"), 17, "strict");
  CHECK(f.error(text) ==
        "net.toml:26:1: channel src.out -> dst.in joins processors 'a' and 'c', which no link joins, and routing is strict; "
        "'a' is linked to: b");
}

TEST_CASE("a syntax error names its place") {
  Fixture f;
  CHECK(f.error("[network]\nname = \"x\nrouting = 3\n").rfind("net.toml:2:", 0) == 0);
  CHECK(f.error("[[processor]]\nid = 7\n") == "net.toml:2:6: processor: 'id' must be a string");
  CHECK(f.error("[netwerk]\n") ==
        "net.toml:1:2: unknown section 'netwerk'; valid: channel, hosts, link, network, process, processor, scenario");
}

TEST_CASE("a bad process parameter is named with its range before anything runs") {
  Fixture f;
  std::string text = kHead + kProcesses + "[[channel]]\nfrom = \"src.out\"\nto = \"dst.in\"\n";
  text.replace(text.find("processor = \"a\""), 15, "processor = \"a\"\nparams = { n = 1000 }");
  const auto t = topology::parse(text, "net.toml", f.r);
  csp::Kernel k;
  CHECK_THROWS_WITH_AS(topology::Network(k, t, f.r, nullptr),
                       "net.toml:22:16: process 'src' parameter 'n' = 1000 is out of range; valid: 0 to 100", topology::Error);
}
