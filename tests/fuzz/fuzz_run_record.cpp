// Fuzz target: run records (DIR/runs/run_<test>.json of `ntsu doe`) through the sweep's resume check,
// studies::reusable_run_metrics, against fixed inputs: those of the seed run_ok_fixed_inputs.json, so
// that its mutations also reach the reuse; the other seeds (real records) are refused at the inputs'
// comparison, after the status and metric checks. A damaged record is to be rerun, never to stop the
// sweep.

#include "fuzz_support.hpp"
#include "ntsu/doe/sweep.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace st = ntsu::studies;
  static const st::Json inputs = {{"ntsu_version", "0.1.0"}, {"test", 1}, {"factors", {{"velocity_m_per_s", 1.94}}}};
  return ntsu::fuzz::guarded([&] { (void)st::reusable_run_metrics(ntsu::fuzz::text(data, size), inputs); });
}
