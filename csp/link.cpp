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
  if (window < 1 || window > kMostWindow) bad("window", std::to_string(window), "1 to 1000000");
  auto finite = [&](const char* field, double v) {
    if (!(v >= 0) || !std::isfinite(v)) bad(field, fmt::format("{}", v), "finite, >= 0");
  };
  finite("jitter.mean_ns", jitter.mean_ns);
  finite("jitter.sigma_ns", jitter.sigma_ns);
  finite("jitter.median_ns", jitter.median_ns);
  finite("jitter.sigma", jitter.sigma);
}

namespace {
// A uniform double in [0, 1) from the top 53 bits of a draw.
double unit(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1p-53; }
// A standard normal draw (Box-Muller, one of the pair): the same on every platform,
// unlike std::normal_distribution.
double standard_normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - unit(rng);  // (0, 1]: the log is finite
  const double u2 = unit(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}
}  // namespace

Time Link::shaped_jitter(std::mt19937_64& rng) const {
  const Jitter& j = params_.jitter;
  double x = 0;
  switch (j.dist) {
    case Jitter::Dist::uniform: break;  // drawn inline by occupy()
    case Jitter::Dist::normal:
      // Truncated at 0 by drawing again: with mean >= 0 at least half the draws stand.
      if (j.sigma_ns <= 0) {
        x = j.mean_ns;
        break;
      }
      do x = j.mean_ns + j.sigma_ns * standard_normal(rng); while (x < 0);
      break;
    case Jitter::Dist::exponential: x = -j.mean_ns * std::log(1.0 - unit(rng)); break;
    case Jitter::Dist::lognormal: x = j.median_ns * std::exp(j.sigma * standard_normal(rng)); break;
  }
  return round_ns(std::min(x, static_cast<double>(kMostJitterNs)));
}

Link::Link(Kernel&, Processor& a, int port_a, Processor& b, int port_b, const LinkParams& p,
           std::uint64_t seed)
    : end_{&a, &b}, port_{port_a, port_b}, params_(p), ack_ns_(round_ns(p.ack_bits * 1e9 / p.bitrate_bps)) {
  if (p.has_jitter()) {
    dir_[0].rng = std::make_unique<std::mt19937_64>(seed);
    dir_[1].rng = std::make_unique<std::mt19937_64>(seed ^ 0x5bd1e995u);
  }
}

std::string Link::label() const {
  return fmt::format("{}:{}-{}:{}", end_[0]->name(), port_[0], end_[1]->name(), port_[1]);
}

}  // namespace csp
