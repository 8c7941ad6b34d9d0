// Fuzz target: soil cards (TOML, field_data/soils/*.toml) through field_data::parse_soil_card (parse,
// strict keys, SoilCard::validate). A card that loads is written back with format_soil_card and read
// again, which must give the same card (but for the last digit or two of a value scaled into the
// file's units, mm and MPa: README.md), and is scaled to the study's middle cone index as a sweep
// does with a given card.

#include "fuzz_support.hpp"
#include "ntsu/field_data/cards.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fd = ntsu::field_data;
  return ntsu::fuzz::guarded([&] {
    const auto card = fd::parse_soil_card(ntsu::fuzz::text(data, size), "fuzz.toml");
    const std::string written = fd::format_soil_card(card, "fuzz");
    const auto back = ntsu::fuzz::must_load([&] { return fd::parse_soil_card(written, "fuzz.toml (written back)"); });
    const std::string again = fd::format_soil_card(back, "fuzz");
    if (!ntsu::fuzz::same_but_rounding(written, again))
      ntsu::fuzz::finding("format_soil_card: the card written back reads back otherwise",
                          ntsu::fuzz::first_difference(written, again).c_str());
    (void)fd::scaled_to_cone_index(card, 0.18);
  });
}
