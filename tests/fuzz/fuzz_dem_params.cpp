// Fuzz target: mini-DEM parameter files (TOML, field_data/dem/*.toml) through
// field_data::parse_dem_params (parse, strict keys, DemParams::validate, the [test] section's particle
// count against its bin). A file that loads is written back with format_dem_params and read again,
// which must give the same parameters (but for the last digit or two of a value scaled into the
// file's units, mm: README.md).

#include "fuzz_support.hpp"
#include "ntsu/field_data/dem_params.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fd = ntsu::field_data;
  return ntsu::fuzz::guarded([&] {
    const fd::DemParamsFile f = fd::parse_dem_params(ntsu::fuzz::text(data, size), "fuzz.toml");
    const std::string written = fd::format_dem_params(f.params, "fuzz");
    const fd::DemParamsFile back = ntsu::fuzz::must_load([&] { return fd::parse_dem_params(written, "fuzz.toml (written back)"); });
    const std::string again = fd::format_dem_params(back.params, "fuzz");
    if (!ntsu::fuzz::same_but_rounding(written, again))
      ntsu::fuzz::finding("format_dem_params: the parameters written back read back otherwise",
                          ntsu::fuzz::first_difference(written, again).c_str());
  });
}
