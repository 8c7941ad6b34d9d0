// Fuzz target: factors files (TOML, `ntsu doe --factors`) through studies::parse_factors (every
// [[factor]]: name, key, levels, low/high, validated), and the factors that load through the built-in
// designs a sweep would make of them (paper, box-behnken, lhs, full-factorial when it has at most
// 1000 runs), each validating the list and every level.

#include <vector>

#include "fuzz_support.hpp"
#include "ntsu/doe/design.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace st = ntsu::studies;
  std::vector<st::Factor> factors;
  ntsu::fuzz::guarded([&] { factors = st::parse_factors(ntsu::fuzz::text(data, size), "fuzz.toml"); });
  if (factors.empty()) return 0;
  ntsu::fuzz::guarded([&] { (void)st::paper_design(factors); });
  ntsu::fuzz::guarded([&] { (void)st::box_behnken_design(factors, 1); });
  ntsu::fuzz::guarded([&] { (void)st::latin_hypercube_design(factors, 3, 1); });
  std::size_t runs = 1;
  for (const st::Factor& f : factors) {
    runs *= f.levels.empty() ? 2 : f.levels.size();  // low and high without levels: 2
    if (runs > 1000) return 0;
  }
  ntsu::fuzz::guarded([&] { (void)st::full_factorial_design(factors); });
  return 0;
}
