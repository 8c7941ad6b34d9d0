#include "ntsu/dem_studies/bed.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <sstream>

#include "ntsu/dem_studies/cone.hpp"
#include "ntsu/errors.hpp"
#include "ntsu/join.hpp"
#include "ntsu/field_data/bed_file.hpp"
#include "ntsu/field_data/dem_params.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/support/checkpoint.hpp"
#include "ntsu/support/interrupt.hpp"
#include "ntsu/support/progress.hpp"

namespace ntsu::studies {
namespace fs = std::filesystem;
namespace dem = soil_surrogate::dem;
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Everything a bed run is made of, checked; `json` is what the checkpoint and the bed file record.
struct BedInputs {
  BedParams params;
  dem::BedSetup setup;
  int threads = 1;
  fs::path out;
  CheckpointFiles checkpoint;
  nlohmann::json json;
};

BedInputs resolve(const BedOptions& o) {
  BedInputs in;
  in.threads = resolve_dem_threads(o.threads);
  if (!o.out) throw InputError("--out: required: the bed file to write");
  in.out = *o.out;
  std::error_code ec;
  if (in.out.filename().empty() || fs::is_directory(in.out, ec))
    throw InputError(fmt::format("--out {}: is a directory; give the bed file's name", in.out.string()));
  if (!(o.checkpoint_every_s > 0.0 && std::isfinite(o.checkpoint_every_s)))
    throw InputError(fmt::format("--checkpoint-every: must be > 0 s (got {})", o.checkpoint_every_s));

  in.params = resolve_bed_params(o.set, o.params_file);
  dem::BedSetup& s = in.setup;
  if (o.length_m) s.length_m = *o.length_m;
  if (o.width_m) s.width_m = *o.width_m;
  if (o.height_m) s.height_m = *o.height_m;
  s.seed = o.seed;
  auto problems = s.validate(in.params.packing);
  for (auto& p : problems)
    for (const char* key : {"length", "width", "height"})
      if (p.rfind(key, 0) == 0) p = "--" + p;
  if (!problems.empty()) throw InputError(join_problems("invalid bed:", problems));
  // the set's bonds must be stable at the time step (checked now, not after the settling)
  if (const auto bad = in.params.params.validate(); !bad.empty())
    throw InputError(join_problems("invalid DEM parameters (" + in.params.set + "):", bad));

  const fs::path dir = in.out.parent_path().empty() ? fs::path(".") : in.out.parent_path();
  check_output_directory(dir);
  in.checkpoint = {in.out.parent_path() / (in.out.filename().string() + ".checkpoint.bin"),
                   in.out.parent_path() / (in.out.filename().string() + ".checkpoint.json")};

  nlohmann::json& j = in.json;
  j["set"] = in.params.set;
  if (o.params_file) j["params_file"] = o.params_file->string();
  if (!o.params_file) {  // where the set's bond scale came from
    const field_data::SetBondScale sc = field_data::set_bond_scale(in.params.set);
    j["bond_scale"] = {{"scale", sc.scale}, {"target_MPa", sc.target_MPa}, {"level", sc.level},
                       {"target", sc.target}, {"report", sc.report}, {"source", "field_data/dem/bond_scales.toml"}};
  }
  j["packing_params"] = field_data::dem_params_json(in.params.packing);
  j["params"] = field_data::dem_params_json(in.params.params);
  j["setup"] = {{"length_m", s.length_m},         {"width_m", s.width_m},           {"height_m", s.height_m},
                {"seed", s.seed},                 {"settle_min_s", s.settle_min_s}, {"settle_max_s", s.settle_max_s},
                {"settle_energy_fraction", s.settle_energy_fraction}};
  j["particles"] = s.particles(in.params.packing);
  return in;
}

std::string progress_detail(const dem::BedBuilder& b) {
  return fmt::format("settling {:.2f} s (at most {:.2f} s)", b.engine().time_s(), b.setup().settle_max_s);
}

std::string state_bytes(const dem::BedBuilder& b) {
  std::ostringstream out(std::ios::binary);
  b.save(out);
  return out.str();
}

std::string size_text(const dem::BedSetup& s) {
  return fmt::format("{:g} x {:g} x {:g} mm", s.length_m * 1e3, s.width_m * 1e3, s.height_m * 1e3);
}

}  // namespace

BedParams resolve_bed_params(const std::optional<std::string>& set, const std::optional<fs::path>& params_file) {
  if (set && params_file)
    throw InputError("give either --set or --params, not both (a parameter file holds its own bond parameters)");
  BedParams b;
  if (params_file) {
    b.params = field_data::load_dem_params(*params_file).params;
    b.packing = b.params;
    b.set = "file:" + params_file->filename().string();
    return b;
  }
  b.set = set.value_or("calibrated");
  b.params = field_data::soil_set_params(b.set);  // bonded at the set's calibrated scale
  // one packing for the three sets: the calibrated set's contact parameters (the sets differ only in
  // their bonds, field_data/reference/dem_scaled_params.csv)
  b.packing = field_data::study_dem_params("calibrated");
  if (const auto keys = dem::differing_contact_keys(b.packing, b.params); !keys.empty())
    throw std::logic_error("set " + b.set + " differs from the calibrated set in more than its bonds: " + keys.front());
  return b;
}

BedReport run_bed(const BedOptions& o) {
  const BedInputs in = resolve(o);
  check_resume(in.checkpoint, o.resume, "bed");

  std::optional<dem::BedBuilder> builder;
  if (o.resume) {
    const std::string bytes = load_checkpoint(in.checkpoint, in.json);
    std::istringstream bi(bytes, std::ios::binary);
    try {
      builder.emplace(dem::BedBuilder::load(bi, in.threads));
    } catch (const std::exception& e) {
      throw InputError(in.checkpoint.state.string() + ": " + e.what());
    }
    if (bi.peek() != std::char_traits<char>::eof())
      throw InputError(in.checkpoint.state.string() + ": damaged: bytes after the saved state");
  } else {
    builder.emplace(in.params.packing, in.setup, in.threads);
  }
  dem::BedBuilder& b = *builder;

  // settle, saving a checkpoint every checkpoint_every_s and on a stop request
  const SignalGuard signals(o.handle_signals);
  ProgressBar bar("ntsu bed", o.progress);
  const auto t0 = Clock::now();
  auto last_checkpoint = t0;
  const std::uint64_t start_steps = b.engine().counters().steps;
  bool interrupted = false;
  while (!b.settled()) {
    std::uint64_t chunk = 200;
    const std::uint64_t step = b.engine().counters().steps;
    if (o.stop_after_steps) chunk = std::min(chunk, start_steps + *o.stop_after_steps - step);
    if (chunk > 0) b.advance(chunk);
    if (bar.enabled()) bar.update(b.progress(), progress_detail(b));
    if (b.settled()) break;
    const std::uint64_t now = b.engine().counters().steps;
    if (signals.triggered() || (o.stop_after_steps && now - start_steps >= *o.stop_after_steps)) {
      interrupted = true;
      break;
    }
    if (seconds_since(last_checkpoint) >= o.checkpoint_every_s) {
      save_checkpoint(in.checkpoint, in.json, state_bytes(b));
      last_checkpoint = Clock::now();
    }
  }
  const std::uint64_t steps = b.engine().counters().steps - start_steps;
  const std::size_t n = b.engine().particle_count();

  BedReport rep;
  if (interrupted) {
    bar.finish();
    save_checkpoint(in.checkpoint, in.json, state_bytes(b));
    rep.interrupted = true;
    rep.text = fmt::format(
        "ntsu bed: interrupted at {:.0f}% ({}); checkpoint saved in {}\n  continue with the same command and --resume\n",
        100.0 * b.progress(), progress_detail(b), in.checkpoint.state.string());
    return rep;
  }

  // bond with the set's parameters, write the bed file, then drop the checkpoint
  if (bar.enabled()) bar.update(1.0, "bonding and writing");
  const dem::Bed bed = b.finish(in.params.set, in.params.params);
  nlohmann::json provenance;
  provenance["command"] = "bed";
  provenance["seed"] = in.setup.seed;
  provenance["inputs"] = in.json;
  field_data::write_bed_file(in.out, bed, provenance);
  remove_checkpoint(in.checkpoint);
  const double wall = seconds_since(t0);
  bar.finish();
  const double pss = wall > 0 ? static_cast<double>(steps) * static_cast<double>(n) / wall : 0.0;
  const field_data::BedFile written = field_data::read_bed_file(in.out);  // verifies what was written

  rep.text = fmt::format("ntsu bed: set {}, {} bin, seed {}\n", bed.set, size_text(in.setup), in.setup.seed);
  rep.text += fmt::format("  {} particles, {} bonds, surface {:.1f} mm, {} {:.2f} s\n", bed.positions.size(), bed.bonds.size(),
                          bed.surface_m * 1e3, bed.settled_to_rest ? "at rest after" : "NOT at rest after", bed.settle_time_s);
  rep.text += fmt::format("  {} steps in {:.1f} s on {} thread(s): {:.3g} particle-steps/s{}\n", steps, wall, in.threads, pss,
                          o.resume ? " (this session, resumed)" : "");
  rep.text += fmt::format("  wrote {} (payload sha256 {})\n", in.out.string(), written.sha256);
  return rep;
}

std::string check_bed(const fs::path& file, const std::optional<std::string>& set, const std::optional<fs::path>& params_file) {
  std::optional<BedParams> expected;
  if (set || params_file) expected = resolve_bed_params(set, params_file);
  const field_data::BedFile f = field_data::read_bed_file(file);
  if (expected) field_data::check_bed_params(f, expected->params, expected->set, file);
  const dem::Bed& bed = f.bed;
  std::string text = fmt::format("{}: ntsu bed file, set {}, {} bin, seed {}: {} particles, {} bonds, surface {:.1f} mm ({} {:.2f} s)\n",
                                 file.string(), bed.set, size_text(bed.setup), bed.setup.seed, bed.positions.size(),
                                 bed.bonds.size(), bed.surface_m * 1e3, bed.settled_to_rest ? "at rest after" : "NOT at rest after",
                                 bed.settle_time_s);
  text += fmt::format("  checksums verified; payload sha256 {}\n", f.sha256);
  if (expected) text += fmt::format("  its parameters are those of {}\n", expected->set);
  text += f.header.dump(2) + "\n";
  return text;
}

}  // namespace ntsu::studies
