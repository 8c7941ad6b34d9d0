// Fuzz target: the cone-index target profile of `ntsu calibrate` (CSV, field_data/dem/targets/*.csv)
// through field_data::parse_cone_target (the table, the columns depth_mm and ci_MPa, their ranges).

#include "fuzz_support.hpp"
#include "ntsu/field_data/cone_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return ntsu::fuzz::guarded([&] { (void)ntsu::field_data::parse_cone_target(ntsu::fuzz::text(data, size), "fuzz.csv"); });
}
