// Fuzz target: checkpoint records (checkpoint.json beside checkpoint.bin, or FILE.checkpoint.json of
// `ntsu bed`) through studies::load_checkpoint: the input is the record, beside a fixed state file
// (the bytes "ntsu fuzz state", whose SHA-256 the seeds record), checked against fixed inputs; the
// refusals list the differing inputs by JSON pointer.

#include "fuzz_support.hpp"
#include "ntsu/support/checkpoint.hpp"

namespace {

/// The inputs that the seeds corpus/checkpoint_record/match* were made with.
const nlohmann::json& expected_inputs() {
  static const nlohmann::json j = {{"setup", {{"seed", 1}, {"particles", 300}, {"bin_mm", {70, 70, 400}}}},
                                   {"threads", 1},
                                   {"set", "calibrated"}};
  return j;
}

ntsu::studies::CheckpointFiles files() {
  const auto& dir = ntsu::fuzz::Scratch::dir();
  (void)ntsu::fuzz::Scratch::write("checkpoint.bin", "ntsu fuzz state");
  return {dir / "checkpoint.bin", dir / "checkpoint.json"};
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const ntsu::studies::CheckpointFiles f = files();
  (void)ntsu::fuzz::Scratch::write("checkpoint.json", ntsu::fuzz::text(data, size));
  return ntsu::fuzz::guarded([&] {
    if (ntsu::studies::load_checkpoint(f, expected_inputs()) != "ntsu fuzz state")
      ntsu::fuzz::finding("load_checkpoint", "accepted, but returned other bytes than the state file's");
  });
}
