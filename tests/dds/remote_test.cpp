// A channel between two OS processes over Cyclone DDS, on loopback (issue 11, test 1):
// each case runs two dds_peer processes (tests/dds/peer.cpp), one host each, and checks
// what both saw. Their domain ids are the test's own, their traffic stays on 127.0.0.1.
#include <doctest/doctest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <map>
#include <string>
#include <thread>
#include <vector>

namespace {

struct Peer {
  int status = -1;
  std::map<std::string, std::string> out;
  std::vector<std::string> lines;  // every line, stderr's too
  double num(const std::string& k) const {
    auto it = out.find(k);
    return it == out.end() ? -1 : std::stod(it->second);
  }
};

// Runs `dds_peer CASE ROLE DOMAIN NETWORK` and reads its key=value lines.
Peer run_peer(const std::string& c, const char* role, int domain) {
  const std::string cmd = std::string(DDS_PEER) + " " + c + " " + role + " " + std::to_string(domain) +
                          " remote_test_" + std::to_string(getpid()) + " 2>&1";
  Peer p;
  FILE* f = popen(cmd.c_str(), "r");
  REQUIRE(f);
  char line[256];
  while (std::fgets(line, sizeof line, f)) {
    std::string s(line);
    if (!s.empty() && s.back() == '\n') s.pop_back();
    p.lines.push_back(s);
    if (auto eq = s.find('='); eq != std::string::npos) p.out[s.substr(0, eq)] = s.substr(eq + 1);
  }
  p.status = pclose(f);
  return p;
}

std::pair<Peer, Peer> run_pair(const std::string& c, int domain) {
  Peer w, r;
  std::thread tw([&] { w = run_peer(c, "w", domain); });
  std::thread tr([&] { r = run_peer(c, "r", domain); });
  tw.join();
  tr.join();
  auto said = [](const Peer& p) {
    std::string s;
    for (const auto& l : p.lines) s += l + "\n";
    return s;
  };
  INFO("writer said:\n", said(w), "reader said:\n", said(r));
  REQUIRE(w.status == 0);
  REQUIRE(r.status == 0);
  return {w, r};
}

}  // namespace

TEST_CASE("between OS processes a channel delivers every value, in order") {
  auto [w, r] = run_pair("order", 81);
  CHECK(w.num("count") == 1000);
  CHECK(r.num("count") == 1000);
  CHECK(r.num("in_order") == 1);
  CHECK(w.num("completed") == 1);
  CHECK(r.num("completed") == 1);
}

TEST_CASE("between OS processes the writer resumes only when the reader has taken the value") {
  auto [w, r] = run_pair("sync", 82);
  CHECK(r.num("done_ms") >= 300);
  // The reader takes the value at 300 ms; the writer cannot have finished before.
  CHECK(w.num("done_ms") >= r.num("done_ms"));
  CHECK(w.num("done_ms") < 2000);
}

TEST_CASE("between OS processes an ALT waits on a remote input beside a timeout") {
  auto [w, r] = run_pair("alt", 83);
  CHECK(r.num("count") == 5);
  CHECK(r.num("in_order") == 1);
  CHECK(r.num("timeouts") >= 10);  // 5 gaps of 50 ms, timeouts of 10 ms
}

TEST_CASE("between OS processes poison from the writer reaches the reader after every value") {
  auto [w, r] = run_pair("poison_w", 84);
  CHECK(w.num("count") == 5);
  CHECK(w.num("poisoned") == 0);
  CHECK(r.num("count") == 5);
  CHECK(r.num("poisoned") == 1);
}

TEST_CASE("between OS processes poison from the reader fails the write it did not take") {
  auto [w, r] = run_pair("poison_r", 85);
  CHECK(r.num("count") == 3);
  CHECK(w.num("count") == 3);  // three completed; the fourth failed
  CHECK(w.num("poisoned") == 1);
}

TEST_CASE("between OS processes poison taken as an answer: every delivered write is true, the one not taken false") {
  auto [w, r] = run_pair("answer", 80);
  CHECK(r.num("count") == 3);
  CHECK(r.num("in_order") == 1);
  CHECK(r.num("poisoned") == 1);  // its own read after its poison: empty
  CHECK(w.num("count") == 3);     // three true; the fourth, not taken, false
  CHECK(w.num("poisoned") == 1);
}

TEST_CASE("between OS processes 100,000 messages cross with none lost or repeated") {
  auto [w, r] = run_pair("burst", 86);
  CHECK(w.num("count") == 100000);
  CHECK(r.num("count") == 100000);
  CHECK(r.num("in_order") == 1);
}

TEST_CASE("between OS processes a pipelined link runs its writer ahead by its window, every value in order") {
  auto [w, r] = run_pair("pipe", 88);
  CHECK(w.num("count") == 100);
  CHECK(r.num("count") == 100);
  CHECK(r.num("in_order") == 1);
  // 100 writes, 8 in flight, each taken no sooner than 30 ms after it was sent: the
  // writer cannot finish before 11 windows' latencies, and synchronously (a round trip
  // each, 6 s) it would take far longer than this bound.
  CHECK(w.num("done_ms") >= 11 * 30);
  CHECK(w.num("done_ms") < 3000);
  CHECK(r.num("done_ms") >= w.num("done_ms"));
}

TEST_CASE("between OS processes a message delivered twice is taken once, and the repeat said in one line") {
  auto [w, r] = run_pair("repeat", 89);
  CHECK(w.num("count") == 10);
  CHECK(r.num("count") == 10);
  CHECK(r.num("in_order") == 1);
  CHECK(r.num("completed") == 1);
  int said = 0;
  for (const auto& l : r.lines) {
    if (l.find("patchpanel: host 'reader': message ") == 0 && l.find(" of channel 'writer->reader' came again from host 'writer'; dropped") != std::string::npos) ++said;
  }
  CHECK(said >= 9);  // (the last may come after the reader has finished)
}

TEST_CASE("between OS processes a message sent the wrong way, or for a channel the host does not have, is dropped and said in one line") {
  auto [w, r] = run_pair("backwards", 90);
  CHECK(w.num("count") == 10);
  CHECK(r.num("count") == 10);
  CHECK(r.num("in_order") == 1);
  CHECK(w.num("completed") == 1);
  int said = 0, stray = 0;
  for (const auto& l : w.lines) {
    if (l == "patchpanel: host 'writer': a message for channel 'writer->reader' came from host 'reader', which reads it; dropped") ++said;
    if (l == "patchpanel: host 'writer': a frame for channel 2 came from host 'reader', which shares no such channel with it; dropped") ++stray;
  }
  CHECK(said == 1);
  CHECK(stray == 1);  // a channel the writer's host does not have
}

TEST_CASE("between OS processes the clocks agree within 50 us on one machine") {
  auto [w, r] = run_pair("order", 87);
  CHECK(std::abs(r.num("clock_offset_us")) < 50);
  CHECK(r.num("clock_uncertainty_us") >= 0);
}
