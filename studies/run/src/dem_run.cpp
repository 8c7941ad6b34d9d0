#include "ntsu/run/dem_run.hpp"
#include "ntsu/join.hpp"

#include <fmt/format.h>

#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <sstream>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/bed_file.hpp"
#include "ntsu/field_data/dem_params.hpp"
#include "ntsu/model/row_unit.hpp"
#include "ntsu/soil_surrogate/dem/dem_soil.hpp"
#include "ntsu/soil_surrogate/dem/vtk.hpp"
#include "ntsu/support/checkpoint.hpp"
#include "ntsu/support/interrupt.hpp"
#include "ntsu/support/jobs.hpp"
#include "ntsu/support/progress.hpp"

namespace ntsu::studies {
namespace {

namespace fs = std::filesystem;
namespace dem = soil_surrogate::dem;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// The checkpoint's bytes: the pipeline's state, then the soil's.
std::string join_state(const std::string& run, const dem::DemSoil& soil) {
  std::ostringstream out(std::ios::binary);
  const std::uint64_t n = run.size();
  out.write(reinterpret_cast<const char*>(&n), sizeof n);
  out.write(run.data(), static_cast<std::streamsize>(run.size()));
  soil.save(out);
  return out.str();
}

/// The soil of a DEM-mode run, built and checked (not started).
struct Prepared {
  model::UnitParams unit;
  std::unique_ptr<dem::DemSoil> soil;
  model::BodyStates at_start{};
};

Prepared prepare(const RunBase& in, const DemModeOptions& o, const field_data::BedFile& bed, int threads) {
  const RunSettings& st = in.settings;
  Prepared pr;
  pr.unit = apply_overrides(in.unit, st);
  dem::DemSoilSettings ds;
  ds.coupling_interval_s = o.coupling_interval_s;
  ds.dem_step_s = o.dem_step_s;
  ds.patch_length_m = o.patch_length_m;
  ds.patch_width_m = o.patch_width_m;
  ds.patch_depth_m = o.patch_depth_m;
  ds.threads = threads;
  ds.velocity_m_per_s = st.velocity_m_per_s;
  ds.duration_s = st.duration_s;
  pr.soil = std::make_unique<dem::DemSoil>(bed.bed, pr.unit, ds);
  // the unit hangs above the bed's highest point at t = 0, as in a surrogate run
  const model::RowUnit m(pr.unit, st.switches, st.velocity_m_per_s);
  const auto y0 = st.initial_state ? *st.initial_state
                                   : model::hanging_initial_state(m, st.drop_clearance_m + pr.soil->highest_surface_m());
  pr.at_start = model::soil_body_states(m, 0.0, y0);
  if (auto p = dem::validate(ds, bed.bed, pr.unit, pr.at_start); !p.empty()) throw InputError(join_lines(p));
  return pr;
}

}  // namespace

double bare_engine_particle_steps_per_s(const RunBase& in, const DemModeOptions& o, std::uint64_t steps) {
  if (!o.bed_file) throw InputError("--bed: the DEM-mode benchmark needs a bed file (ntsu bed --out FILE)");
  const field_data::BedFile bed = field_data::read_bed_file(*o.bed_file);
  Prepared pr = prepare(in, o, bed, resolve_jobs(o.threads));
  pr.soil->start(pr.at_start);
  // the run's engine and particles, the bodies lifted 10 m clear of the bed (culled at once)
  dem::Engine e = pr.soil->engine();
  for (std::size_t b = 0; b < e.body_count(); ++b) {
    auto pose = e.body_pose(b);
    pose.position.z += 10.0;
    e.set_body_state(b, pose, {});
  }
  for (std::uint32_t i = 0; i < e.particle_count(); ++i) e.set_fixed(i, false);
  e.step(1);  // the first step builds the neighbour lists
  const auto t0 = Clock::now();
  e.step(steps);
  const double wall = seconds_since(t0);
  return wall > 0.0 ? static_cast<double>(steps) * static_cast<double>(e.particle_count()) / wall : 0.0;
}

const std::vector<std::string>& dem_mode_option_names() {
  static const std::vector<std::string> names{"--bed", "--set", "--patch-length", "--patch-width", "--patch-depth", "--coupling-interval",
                                              "--dem-step", "--threads", "--vtk-every", "--resume"};
  return names;
}

namespace {

/// The bed of `o`, read and checked with the options that do not depend on a run.
field_data::BedFile checked_bed(const DemModeOptions& o) {
  if (!o.bed_file)
    throw InputError("--bed: the DEM mode needs a prepared bed; make one with `ntsu bed --set " +
                     o.set.value_or("calibrated") + " --out FILE` and pass --bed FILE");
  field_data::BedFile bed = field_data::read_bed_file(*o.bed_file);
  if (o.set) field_data::check_bed_params(bed, field_data::soil_set_params(*o.set), *o.set, *o.bed_file);
  if (!(std::isfinite(o.vtk_every_s) && o.vtk_every_s >= 0.0))
    throw InputError(fmt::format("--vtk-every: must be >= 0 s (got {})", o.vtk_every_s));
  if (!(std::isfinite(o.checkpoint_every_s) && o.checkpoint_every_s > 0.0))
    throw InputError(fmt::format("--checkpoint-every: must be > 0 s (got {})", o.checkpoint_every_s));
  if (o.threads < 0) throw InputError(fmt::format("--threads: must be >= 0 (0: every core) (got {})", o.threads));
  return bed;
}

}  // namespace

void check_dem_runs(const std::vector<RunBase>& runs, const DemModeOptions& o) {
  const field_data::BedFile bed = checked_bed(o);
  const int threads = resolve_jobs(o.threads);
  for (const RunBase& in : runs) (void)prepare(in, o, bed, threads);
}

DemRunReport run_dem(const RunBase& in, const DemModeOptions& o, const fs::path& out_dir, bool write_files) {
  const RunSettings& st = in.settings;
  // ---- everything checked before any work or write
  const field_data::BedFile bed = checked_bed(o);
  const int threads = resolve_jobs(o.threads);

  Prepared pr = prepare(in, o, bed, threads);
  const model::UnitParams& unit = pr.unit;
  dem::DemSoil& soil = *pr.soil;
  const model::BodyStates& at_start = pr.at_start;

  Json inputs = in.json;
  inputs["bed_file"] = o.bed_file->string();
  inputs["bed_sha256"] = bed.sha256;
  inputs["bed_set"] = bed.bed.set;
  inputs["coupling_interval_s"] = o.coupling_interval_s;
  inputs["dem_step_s"] = o.dem_step_s;
  inputs["patch_length_m"] = o.patch_length_m ? Json(*o.patch_length_m) : Json("default");
  inputs["patch_width_m"] = o.patch_width_m ? Json(*o.patch_width_m) : Json("default");
  inputs["patch_depth_m"] = o.patch_depth_m ? Json(*o.patch_depth_m) : Json("default");
  inputs["threads"] = threads;
  // the cone index and the surrogate's fields do not apply: the bed is the soil
  for (const char* key : {"soil_card", "soil_name", "soil_status", "cone_index_MPa", "roughness", "heterogeneity"})
    inputs.erase(key);

  const CheckpointFiles cp{out_dir / "checkpoint.bin", out_dir / "checkpoint.json"};
  if (write_files) {
    check_output_directory(out_dir);
    check_resume(cp, o.resume, "DEM-mode run");
  } else if (o.resume) {
    throw InputError("--resume: needs the run's output directory");
  }

  // ---- build and (maybe) restore
  soil.start(at_start);
  RunControl control;
  if (o.resume) {
    const std::string bytes = load_checkpoint(cp, inputs);
    std::uint64_t n = 0;
    if (bytes.size() < sizeof n) throw InputError(cp.state.string() + ": truncated");
    std::memcpy(&n, bytes.data(), sizeof n);
    if (n > bytes.size() - sizeof n) throw InputError(cp.state.string() + ": truncated");
    control.resume_state = bytes.substr(sizeof n, n);
    std::istringstream rest(bytes.substr(sizeof n + n), std::ios::binary);
    try {
      soil.load(rest);
    } catch (const std::exception& e) {
      throw InputError(cp.state.string() + ": " + e.what());
    }
  }

  const SignalGuard signals(o.handle_signals);
  ProgressBar bar("ntsu simulate (dem)", o.progress);
  const auto t0 = Clock::now();
  auto last_checkpoint = t0;
  const std::uint64_t particle_steps0 = soil.counters().particle_steps;
  const std::uint64_t moving_steps0 = soil.counters().moving_particle_steps;
  long intervals = 0;
  bool interrupted = false;
  double next_vtk = o.vtk_every_s;
  const auto snapshot = [&](double t) {
    const long step = std::lround(t / o.dem_step_s);
    const std::string title = fmt::format("ntsu {} simulate dem t={:.4f} s", ntsu_version(), t);
    write_files_atomically(out_dir / "vtk", {{fmt::format("particles_{:08d}.vtk", step), dem::particles_vtk(soil.engine(), title)},
                                             {fmt::format("bodies_{:08d}.vtk", step), soil.bodies_vtk(title)}});
  };
  if (o.vtk_every_s > 0.0 && write_files && !o.resume) snapshot(0.0);
  if (o.vtk_every_s > 0.0 && o.resume) {
    // the next snapshot after the checkpoint's time is found at the first exchange
    next_vtk = 0.0;
  }
  control.after_exchange = [&](double t, const std::function<std::string()>& state) {
    ++intervals;
    if (o.vtk_every_s > 0.0 && write_files) {
      if (next_vtk == 0.0) next_vtk = o.vtk_every_s * (std::floor(t / o.vtk_every_s + 1e-9) + 1.0);
      if (t + 1e-12 >= next_vtk) {
        snapshot(t);
        next_vtk += o.vtk_every_s;
      }
    }
    if (bar.enabled())
      bar.update(t / st.duration_s, fmt::format("t {:.3f} s, {} particles", t, soil.engine().particle_count()));
    const bool stop = signals.triggered() || (o.stop_after_intervals && intervals >= *o.stop_after_intervals) ||
                      (o.stop_requested && o.stop_requested());
    if (write_files && (stop || seconds_since(last_checkpoint) >= o.checkpoint_every_s)) {
      save_checkpoint(cp, inputs, join_state(state(), soil));
      last_checkpoint = Clock::now();
    }
    if (stop) interrupted = true;
    return stop;
  };

  DemRunReport rep;
  rep.inputs = inputs;
  rep.result = simulate_on(unit, {"dem", nullptr, &soil}, st, &control);
  rep.wall_time_s = seconds_since(t0);
  bar.finish();
  const auto& c = soil.counters();
  const double pss = rep.wall_time_s > 0.0
                         ? static_cast<double>(c.particle_steps - particle_steps0) / rep.wall_time_s
                         : 0.0;
  rep.dem = {{"bed_file", o.bed_file->string()},
             {"bed_sha256", bed.sha256},
             {"bed_set", bed.bed.set},
             {"bed_particles", bed.bed.positions.size()},
             {"bed_length_m", bed.bed.setup.length_m},
             {"coupling_interval_s", o.coupling_interval_s},
             {"dem_step_s", o.dem_step_s},
             {"dem_steps", c.dem_steps},
             {"moving_patch", !soil.whole_bed()},
             {"patch_length_m", soil.whole_bed() ? bed.bed.setup.length_m : soil.patch_length_m()},
             {"patch_width_m", soil.patch_width_m()},
             {"patch_depth_m", soil.patch_depth_m()},
             {"particles_now", soil.engine().particle_count()},
             {"particles_max", c.max_particles},
             {"particles_moving_max", c.max_moving_particles},
             {"particles_placed", c.particles_placed},
             {"particles_retired", c.particles_retired},
             {"bed_tiles_used", soil.bed_tiles_used()},
             {"bonds_broken", c.bonds_broken},
             {"neighbour_rebuilds", soil.engine().counters().neighbour_rebuilds},
             {"threads", threads}};
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  rep.dem["performance"] = {{"wall_time_s", rep.wall_time_s},
                            {"peak_memory_MiB", static_cast<double>(usage.ru_maxrss) / 1024.0},
                            {"particle_steps_this_session", c.particle_steps - particle_steps0},
                            {"particle_steps_per_s", pss},
                            {"moving_particle_steps_per_s",
                             rep.wall_time_s > 0.0
                                 ? static_cast<double>(c.moving_particle_steps - moving_steps0) / rep.wall_time_s
                                 : 0.0},
                            {"resumed", o.resume}};
  if (interrupted) {
    rep.interrupted = true;
    rep.text = fmt::format(
        "ntsu simulate (dem): interrupted at t = {:.4f} s of {} s; checkpoint saved in {}\n"
        "  continue with the same command and --resume\n",
        rep.result.stopped_at_s, st.duration_s, cp.state.string());
    return rep;
  }
  if (write_files) {
    write_run_outputs(out_dir, rep.result, inputs, st.seed, {{"dem", rep.dem}});
    remove_checkpoint(cp);
  }
  rep.text = fmt::format(
      "  DEM mode: bed {} ({} particles, set {}), {} patch, up to {} particles in the engine ({} moving);\n"
      "  {} DEM steps of {} s, coupling every {} s; {:.0f} s wall, {:.3g} particle-steps/s on {} threads\n",
      o.bed_file->string(), bed.bed.positions.size(), bed.bed.set,
      soil.whole_bed() ? std::string("whole-bed")
                       : fmt::format("{:.2f} m x {:.2f} m x {:.3f} m", soil.patch_length_m(), soil.patch_width_m(),
                                     soil.patch_depth_m()),
      c.max_particles, c.max_moving_particles, c.dem_steps, o.dem_step_s, o.coupling_interval_s, rep.wall_time_s,
      pss, threads);
  return rep;
}

}  // namespace ntsu::studies
