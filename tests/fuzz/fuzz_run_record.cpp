// Fuzz target: run records (DIR/runs/run_<test>.json of `ntsu doe`) through the sweep's resume check,
// studies::reusable_run_metrics, against the inputs the record itself holds (when it has some, else
// fixed ones), so that records reach the checks behind the inputs' match (status ok, every metric a
// number). A damaged record is to be rerun, never to stop the sweep.

#include "fuzz_support.hpp"
#include "ntsu/doe/sweep.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace st = ntsu::studies;
  const auto text = ntsu::fuzz::text(data, size);
  static const st::Json fixed = {{"ntsu_version", "0.1.0"}, {"test", 1}, {"factors", {{"velocity_m_per_s", 1.94}}}};
  // the record's own inputs when it has some (read by the harness without exceptions), else fixed ones
  const st::Json rec = st::Json::parse(text, nullptr, false);
  const bool own = rec.is_object() && rec.contains("inputs");
  return ntsu::fuzz::guarded([&] { (void)st::reusable_run_metrics(text, own ? rec["inputs"] : fixed); });
}
