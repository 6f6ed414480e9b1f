// tools/patchpanel.cpp: the command line. Subcommands each do one job and exit
// non-zero with a one-line message on bad input.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <exception>

#include "commstime.hpp"

int main(int argc, char** argv) {
  CLI::App app{"patchpanel: an occam/transputer CSP runtime and the Yale Spatial Juggler"};
  app.require_subcommand(1);

  auto* ct = app.add_subcommand("commstime", "run occam-pi's commstime ring on one virtual T800 and time it");
  std::uint64_t loops = 1'000'000;
  bool par_delta = false;
  std::string trace;
  ct->add_option("--loops", loops, "values sent round the ring")->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1} << 40));
  ct->add_flag("--par-delta", par_delta, "delta outputs its two copies in a PAR (default: SEQ)");
  ct->add_option("--trace", trace, "write a Chrome trace-event JSON file (opens in Perfetto)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    fmt::print(stderr, "patchpanel: {}; see 'patchpanel --help'\n", e.what());
    return 2;
  }
  try {
    if (*ct) {
      const auto r = demos::run_commstime(loops, par_delta ? demos::Delta::par : demos::Delta::seq, trace);
      fmt::print("commstime ({} delta): {} loops in {:.3f} s wall: {:.1f} ns per loop, {:.2f} ns per communication\n",
                 par_delta ? "PAR" : "SEQ", r.loops, r.wall_seconds, r.ns_per_loop(), r.ns_per_comm());
      if (r.last_value != r.loops - 1) {
        fmt::print(stderr, "patchpanel: commstime: last value {} but expected {}\n", r.last_value, r.loops - 1);
        return 1;
      }
      if (!trace.empty()) fmt::print("trace written to {}\n", trace);
    }
  } catch (const std::exception& e) {
    fmt::print(stderr, "patchpanel: {}\n", e.what());
    return 1;
  }
  return 0;
}
