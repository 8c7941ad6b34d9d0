// Fuzz target: doe_levels.csv, the study's factor levels (Table 5), through field_data::load_doe_levels (reference_table_support.hpp: the
// input as the table, behind a manifest with its own checksum).

#include "reference_table_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return ntsu::fuzz::reference_table("doe_levels.csv", data, size,
                                     [](const auto& manifest) { return ntsu::field_data::load_doe_levels(manifest); });
}
