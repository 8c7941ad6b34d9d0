// Fuzz target: the DEM checkpoints' state (checkpoint.bin of `ntsu cone`, FILE.checkpoint.bin of
// `ntsu bed`) through ConeTest::load and BedBuilder::load, each reading an Engine::load state after
// its own header, as studies/dem/src/cone.cpp and bed.cpp resume them. Their contract: a damaged or
// foreign state is a std::runtime_error "checkpoint: ..." (or an InputError for parameters that are
// not valid), which the callers turn into an InputError naming the file; anything else (bad_alloc,
// length_error, a crash, a sanitizer report) is a finding. The SHA-256 record beside the state is
// fuzz_checkpoint_record's: here every input is taken as a state that passed it.

#include <istream>
#include <stdexcept>
#include <sstream>
#include <string>

#include "fuzz_support.hpp"
#include "ntsu/soil_surrogate/dem/bed.hpp"
#include "ntsu/soil_surrogate/dem/cone_test.hpp"

namespace {

template <class Load>
void load_state(const std::string& bytes, Load&& load) {
  try {
    std::istringstream in(bytes, std::ios::binary);
    load(in);
    (void)in.peek();  // the callers then refuse bytes after the state
  } catch (const ntsu::InputError&) {
  } catch (const std::runtime_error& e) {
    if (std::string_view(e.what()).find("checkpoint") == std::string_view::npos)
      ntsu::fuzz::finding(typeid(e).name(), e.what());
  } catch (const std::exception& e) {
    ntsu::fuzz::finding(typeid(e).name(), e.what());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace dem = ntsu::soil_surrogate::dem;
  const std::string bytes(ntsu::fuzz::text(data, size));
  load_state(bytes, [](std::istream& in) {
    const dem::ConeTest t = dem::ConeTest::load(in, 1);
    (void)t.engine().particle_count();
  });
  load_state(bytes, [](std::istream& in) {
    const dem::BedBuilder b = dem::BedBuilder::load(in, 1);
    (void)b.engine().particle_count();
  });
  return 0;
}
