// Fuzz target: field_data/reference/manifest.toml (every shipped table's file, SHA-256, source and
// provenance) through field_data::load_reference_manifest, read from a scratch directory.

#include "fuzz_support.hpp"
#include "ntsu/field_data/reference_data.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto dir = ntsu::fuzz::Scratch::dir();
  (void)ntsu::fuzz::Scratch::write("manifest.toml", ntsu::fuzz::text(data, size));
  return ntsu::fuzz::guarded([&] { (void)ntsu::field_data::load_reference_manifest(dir); });
}
