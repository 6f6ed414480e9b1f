// The bisection of `sweep --critical` (tools/bisect.hpp) on synthetic success curves whose
// 50 % point is known: it finds it, with its bracket, in log2(n) + 1 rounds.
#include "tools/bisect.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <map>
#include <set>
#include <vector>

namespace {

// Success rates by index, a step down at `edge` per axis; counts what was evaluated.
struct Curves {
  std::vector<std::size_t> edge;
  std::vector<std::set<std::size_t>> asked;
  int rounds = 0;
  std::vector<tools::Critical> run(const std::vector<std::size_t>& n) {
    asked.assign(n.size(), {});
    return tools::bisect(
        n,
        [&](const std::vector<std::vector<std::size_t>>& need) {
          ++rounds;
          for (std::size_t a = 0; a < need.size(); ++a) {
            for (std::size_t i : need[a]) {
              CHECK(i < n[a]);
              CHECK(asked[a].insert(i).second);  // never the same point twice
            }
          }
        },
        [&](std::size_t a, std::size_t i) {
          REQUIRE(asked[a].count(i));  // only what was evaluated is read
          return i < edge[a] ? 0.75 : 0.25;
        });
  }
};

}  // namespace

TEST_CASE("bisection finds the first index below 50 % success, with its bracket, for several axes at once") {
  Curves c;
  c.edge = {1, 37, 100, 64};
  const auto found = c.run({101, 101, 101, 65});
  for (std::size_t a = 0; a < found.size(); ++a) {
    CAPTURE(a);
    CHECK(found[a].found == tools::Critical::Found::at);
    CHECK(found[a].upper == c.edge[a]);
    CHECK(found[a].lower == c.edge[a] - 1);
  }
  // Both ends, then halving a bracket of 100: 1 + ceil(log2(100)) rounds.
  CHECK(c.rounds == 1 + 7);
  CHECK(c.asked[1].size() <= 2 + 7);
}

TEST_CASE("bisection says when the curve never drops or drops at once") {
  Curves c;
  c.edge = {1000, 0, 5};
  const auto found = c.run({10, 10, 1});
  CHECK(found[0].found == tools::Critical::Found::holds_throughout);
  CHECK(found[0].lower == 9);
  CHECK(found[1].found == tools::Critical::Found::fails_at_start);
  CHECK(found[1].upper == 0);
  CHECK(found[2].found == tools::Critical::Found::holds_throughout);  // one value, and it holds
  CHECK(c.rounds == 1);
}

TEST_CASE("bisection on a rate that falls gradually stops at the first value under one half") {
  // A logistic fall centred at 42.3 on an axis of 0..99: the first index under 0.5 is 43.
  const std::size_t n = 100;
  std::size_t rounds = 0;
  const auto found = tools::bisect(
      {n}, [&](const std::vector<std::vector<std::size_t>>&) { ++rounds; },
      [](std::size_t, std::size_t i) { return 1 / (1 + std::exp((static_cast<double>(i) - 42.3) / 3)); });
  CHECK(found[0].found == tools::Critical::Found::at);
  CHECK(found[0].upper == 43);
  CHECK(found[0].lower == 42);
  CHECK(rounds <= 8);
}
