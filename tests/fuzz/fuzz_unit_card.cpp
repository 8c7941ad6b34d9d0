// Fuzz target: unit cards (TOML, field_data/units/*.toml) through field_data::parse_unit_card, which
// parses, reads every key strictly and validates the unit (model::UnitParams::validate).

#include "fuzz_support.hpp"
#include "ntsu/field_data/cards.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return ntsu::fuzz::guarded([&] { (void)ntsu::field_data::parse_unit_card(ntsu::fuzz::text(data, size), "fuzz.toml"); });
}
