#pragma once
// Shared by the reference-table targets (fuzz_doe_levels, fuzz_published_runs, fuzz_field_test):
// one table of field_data/reference/ through its loader. The loaders read the file that a manifest
// names and verify its SHA-256 first: the target's manifest is the shipped one (its columns) moved to
// the scratch directory, where the table's file is a link to the input, with the input's own
// checksum, so that every input reaches the header check and the parsing behind it.

#include <string>
#include <system_error>

#include "fuzz_support.hpp"
#include "ntsu/field_data/reference_data.hpp"

namespace ntsu::fuzz {

/// Runs `load(manifest)` on the input taken as the table `name` (e.g. "doe_levels.csv").
template <class Load>
int reference_table(const char* name, const std::uint8_t* data, std::size_t size, Load&& load) {
  namespace fd = ntsu::field_data;
  static fd::ReferenceManifest manifest = [&] {
    fd::ReferenceManifest m = fd::load_reference_manifest();
    m.dir = Scratch::dir();
    (void)m.entry(name);  // it is in the shipped manifest
    std::error_code ec;
    std::filesystem::create_symlink("input", m.dir / name, ec);
    if (ec) finding("scratch", ec.message().c_str());
    return m;
  }();
  const auto bytes = text(data, size);
  (void)Scratch::write("input", bytes);
  const std::string sum = fd::sha256_hex(bytes);
  for (auto& e : manifest.files) e.sha256 = sum;  // only this table is read
  return guarded([&] { (void)load(manifest); });
}

}  // namespace ntsu::fuzz
