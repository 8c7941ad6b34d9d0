// Fuzz target: doe_results_calibration.csv, the published runs (Table 6), through field_data::load_published_runs (reference_table_support.hpp: the
// input as the table, behind a manifest with its own checksum).

#include "reference_table_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return ntsu::fuzz::reference_table("doe_results_calibration.csv", data, size,
                                     [](const auto& manifest) { return ntsu::field_data::load_published_runs(manifest); });
}
