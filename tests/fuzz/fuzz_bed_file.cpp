// Fuzz target: bed files (`ntsu bed --out FILE`: a JSON header line, then the binary payload) through
// field_data::read_bed_file, and a bed that loads through check_bed_params against the calibrated
// set, as a DEM-mode run checks it. Each input is read twice: as it is (most mutations then fail the
// header's or the payload's SHA-256), and with both checksums made to match its bytes, so that
// mutations reach the header's fields, the counts and the payload behind the checks.

#include <string>

#include <nlohmann/json.hpp>

#include "fuzz_support.hpp"
#include "ntsu/field_data/bed_file.hpp"
#include "ntsu/field_data/dem_params.hpp"
#include "ntsu/field_data/reference_data.hpp"

namespace {

namespace fd = ntsu::field_data;

void read_and_check(const std::string& bytes) {
  static const ntsu::soil_surrogate::dem::DemParams calibrated = fd::study_dem_params("calibrated");
  const auto file = ntsu::fuzz::Scratch::write("fuzz.bed", bytes);
  ntsu::fuzz::guarded([&] {
    const fd::BedFile bed = fd::read_bed_file(file);
    fd::check_bed_params(bed, calibrated, "calibrated", file);
  });
}

/// The input with header_sha256 and payload_sha256 set to match it (as bed_file.cpp computes them);
/// empty when its first line is not a JSON object.
std::string with_matching_checksums(const std::string& bytes) {
  const auto eol = bytes.find('\n');
  if (eol == std::string::npos) return {};
  nlohmann::json h = nlohmann::json::parse(bytes.substr(0, eol), nullptr, false);
  if (!h.is_object()) return {};
  h["payload_sha256"] = fd::sha256_hex(std::string_view(bytes).substr(eol + 1));
  h.erase("header_sha256");
  h["header_sha256"] = fd::sha256_hex(h.dump());
  return h.dump() + bytes.substr(eol);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(ntsu::fuzz::text(data, size));
  read_and_check(bytes);
  if (const std::string fixed = with_matching_checksums(bytes); !fixed.empty() && fixed != bytes) read_and_check(fixed);
  return 0;
}
