// tools/commstime.hpp: the commstime benchmark of occam-pi's course examples.
//
// Four processes in a ring: prefix -> delta -> succ -> prefix, and delta -> consume.
// One loop is one value around the ring: four communications.
#pragma once

#include <cstdint>
#include <string>

#include "csp/csp.hpp"

namespace demos {

/// How delta outputs its two copies: one after the other, or in a PAR of two.
enum class Delta { seq, par };

struct CommstimeResult {
  std::uint64_t loops = 0;
  double wall_seconds = 0;
  std::uint64_t resumes = 0;   // process resumptions the kernel made
  std::uint64_t last_value = 0;
  std::string trace_error;     // "" or why the trace file could not be written
  double ns_per_loop() const { return wall_seconds * 1e9 / static_cast<double>(loops); }
  double ns_per_comm() const { return ns_per_loop() / 4; }
};

/// Runs `loops` loops of commstime on one T800 in virtual time; `trace_path` if not empty.
CommstimeResult run_commstime(std::uint64_t loops, Delta delta, const std::string& trace_path = "");

}  // namespace demos
