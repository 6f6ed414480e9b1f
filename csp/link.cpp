// csp/link.cpp: the timing model of a serial link.
#include "csp/link.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "csp/kernel.hpp"

namespace csp {

void LinkParams::validate() const {
  auto bad = [](const char* field, const std::string& got, const char* range) {
    throw std::invalid_argument(fmt::format("link parameter {} = {} is out of range; valid: {}", field, got, range));
  };
  if (!(bitrate_bps > 0) || !std::isfinite(bitrate_bps)) bad("bitrate_bps", fmt::format("{}", bitrate_bps), "> 0");
  if (bits_per_byte < 8 || bits_per_byte > 64) bad("bits_per_byte", std::to_string(bits_per_byte), "8 to 64");
  if (overhead_ns < 0) bad("overhead_ns", std::to_string(overhead_ns), ">= 0");
  if (latency_ns < 0) bad("latency_ns", std::to_string(latency_ns), ">= 0");
  if (jitter_ns < 0) bad("jitter_ns", std::to_string(jitter_ns), ">= 0");
  if (ack_bits < 0) bad("ack_bits", std::to_string(ack_bits), ">= 0");
}

Link::Link(Kernel&, Processor& a, int port_a, Processor& b, int port_b, const LinkParams& p,
           std::uint64_t seed)
    : end_{&a, &b}, port_{port_a, port_b}, params_(p), ack_ns_(round_ns(p.ack_bits * 1e9 / p.bitrate_bps)) {
  if (p.jitter_ns > 0) {
    dir_[0].rng = std::make_unique<std::mt19937_64>(seed);
    dir_[1].rng = std::make_unique<std::mt19937_64>(seed ^ 0x5bd1e995u);
  }
}

std::string Link::label() const {
  return fmt::format("{}:{}-{}:{}", end_[0]->name(), port_[0], end_[1]->name(), port_[1]);
}

}  // namespace csp
