// splitmix64 (Steele, Lea, Flood 2014): the same draws on every platform and standard library,
// for everything the tools draw themselves (sweep random sets, generated scenario families).
#pragma once

#include <cstdint>

namespace tracetwin::tools {

inline std::uint64_t next_random(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// Uniform in [lo, hi): the top 53 bits of the next draw.
inline double uniform(std::uint64_t& state, double lo, double hi) {
  const double u = static_cast<double>(next_random(state) >> 11) * 0x1.0p-53;
  return lo + (hi - lo) * u;
}

}  // namespace tracetwin::tools
