// Fuzz target: field_test.toml, the field test's settings and records, through field_data::load_field_test (reference_table_support.hpp: the
// input as the table, behind a manifest with its own checksum).

#include "reference_table_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return ntsu::fuzz::reference_table("field_test.toml", data, size,
                                     [](const auto& manifest) { return ntsu::field_data::load_field_test(manifest); });
}
