// Fuzz target: the reference study's tables (field_data/reference/) through their loaders: the
// input is taken as doe_levels.csv (load_doe_levels), doe_results_calibration.csv
// (load_published_runs), field_test.toml (load_field_test) and manifest.toml
// (load_reference_manifest). The loaders read a file named by a manifest and verify its SHA-256
// first: the target's manifest is the shipped one (its columns) with the input's own checksum, so
// that every input reaches the header check and the parsing behind it.

#include <string>
#include <system_error>

#include "fuzz_support.hpp"
#include "ntsu/field_data/reference_data.hpp"

namespace {

namespace fd = ntsu::field_data;

constexpr const char* kTables[] = {"doe_levels.csv", "doe_results_calibration.csv", "field_test.toml"};

/// The shipped manifest moved to the scratch directory, where each table's file and manifest.toml
/// are links to the one input file.
fd::ReferenceManifest scratch_manifest() {
  fd::ReferenceManifest m = fd::load_reference_manifest();
  m.dir = ntsu::fuzz::Scratch::dir();
  for (const char* name : kTables) (void)m.entry(name);  // each one is in the shipped manifest
  for (const char* name : {kTables[0], kTables[1], kTables[2], "manifest.toml"}) {
    std::error_code ec;
    std::filesystem::create_symlink("input", m.dir / name, ec);
    if (ec) ntsu::fuzz::finding("scratch", ec.message().c_str());
  }
  return m;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static fd::ReferenceManifest manifest = scratch_manifest();
  const auto text = ntsu::fuzz::text(data, size);
  (void)ntsu::fuzz::Scratch::write("input", text);
  const std::string sum = fd::sha256_hex(text);
  for (auto& e : manifest.files) e.sha256 = sum;  // only the three tables are read
  ntsu::fuzz::guarded([&] { (void)fd::load_doe_levels(manifest); });
  ntsu::fuzz::guarded([&] { (void)fd::load_published_runs(manifest); });
  ntsu::fuzz::guarded([&] { (void)fd::load_field_test(manifest); });
  return ntsu::fuzz::guarded([&] { (void)fd::load_reference_manifest(manifest.dir); });
}
