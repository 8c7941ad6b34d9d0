// Fuzz target: field accelerometer records (CSV) through field_data::parse_accelerometer_record, the
// text half of load_accelerometer_record: once with the default spec (every column but time_s a
// channel, the rate from the time column) and once as `ntsu field --unit g --rate 1000` asks (64
// samples at least, the rate checked against the time column or used without one).

#include "fuzz_support.hpp"
#include "ntsu/field_data/accelerometer.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fd = ntsu::field_data;
  const auto text = ntsu::fuzz::text(data, size);
  ntsu::fuzz::guarded([&] { (void)fd::parse_accelerometer_record(text, "fuzz.csv", fd::AccelerometerRecordSpec{}); });
  return ntsu::fuzz::guarded([&] {
    fd::AccelerometerRecordSpec spec;
    spec.scale_to_m_per_s2 = fd::kStandardGravity_m_per_s2;
    spec.rate_Hz = 1000.0;
    spec.min_samples = 64;
    (void)fd::parse_accelerometer_record(text, "fuzz.csv", spec);
  });
}
