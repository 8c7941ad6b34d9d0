// Fuzz target: a design of the user's runs (CSV, `ntsu doe --design FILE.csv`) through
// studies::csv_design, the text half of load_csv_design (the table, factor columns by name or key, the
// test column, every level checked), against the study's Table 5 factors, as `ntsu doe` calls it
// without and with --factors.

#include "fuzz_support.hpp"
#include "ntsu/doe/design.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace st = ntsu::studies;
  static const std::vector<st::Factor> table5 = st::default_factors();
  const auto text = ntsu::fuzz::text(data, size);
  bool loaded = false;
  ntsu::fuzz::guarded([&] {
    (void)st::csv_design(text, "fuzz.csv", table5, false);
    loaded = true;
  });
  // with --factors the same reading is stricter (every factor needs a column): only a design that
  // loads without can tell more (and the target stays lean: refusals build long messages)
  if (loaded) ntsu::fuzz::guarded([&] { (void)st::csv_design(text, "fuzz.csv", table5, true); });
  return 0;
}
