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
    : end_{&a, &b}, port_{port_a, port_b}, params_(p) {
  dir_[0].rng.seed(seed);
  dir_[1].rng.seed(seed ^ 0x5bd1e995u);
}

std::string Link::label() const {
  return fmt::format("{}:{}-{}:{}", end_[0]->name(), port_[0], end_[1]->name(), port_[1]);
}

int Link::direction_from(const Processor& from) const {
  if (&from == end_[0]) return 0;
  if (&from == end_[1]) return 1;
  return -1;
}

Time Link::transmission_ns(std::size_t bytes) const {
  const double bits = static_cast<double>(bytes) * params_.bits_per_byte;
  return params_.overhead_ns + round_ns(bits * 1e9 / params_.bitrate_bps);
}

Time Link::occupy(int dir, Time now, Time duration, Time* start) {
  Direction& d = dir_[dir];
  const Time s = std::max(now, d.free_at);
  d.free_at = s + duration;
  d.busy_ns += duration;
  if (start) *start = s;
  Time arrival = d.free_at + params_.latency_ns;
  if (params_.jitter_ns > 0) arrival += static_cast<Time>(d.rng() % static_cast<std::uint64_t>(params_.jitter_ns + 1));
  arrival = std::max(arrival, d.last_arrival);  // a serial line delivers in order
  d.last_arrival = arrival;
  return arrival;
}

Time Link::send(int dir, Time now, std::size_t bytes, Time* start) {
  dir_[dir].messages += 1;
  dir_[dir].bytes += bytes;
  return occupy(dir, now, transmission_ns(bytes), start);
}

Time Link::acknowledge(int dir, Time now) {
  const Time ack_ns = round_ns(params_.ack_bits * 1e9 / params_.bitrate_bps);
  return occupy(1 - dir, now, ack_ns, nullptr);
}

}  // namespace csp
