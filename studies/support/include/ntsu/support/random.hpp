#pragma once
/// Portable draws from std::mt19937_64 (whose output sequence the standard fixes): the same numbers
/// for a seed on every platform, unlike std::uniform_int_distribution, whose algorithm the standard
/// leaves to each library.

#include <cstdint>
#include <limits>
#include <random>

namespace ntsu::studies {

/// An unbiased integer in [0, m), m >= 1 (rejection of the top remainder).
[[nodiscard]] inline std::uint64_t uniform_below(std::mt19937_64& rng, std::uint64_t m) {
  const std::uint64_t max = std::numeric_limits<std::uint64_t>::max();
  const std::uint64_t limit = max - max % m;
  std::uint64_t x = 0;
  do x = rng();
  while (x >= limit);
  return x % m;
}

/// A double in [0, 1) from the top 53 bits.
[[nodiscard]] inline double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

}  // namespace ntsu::studies
