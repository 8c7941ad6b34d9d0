#include "ntsu/errors.hpp"
#include "ntsu/join.hpp"
#include "ntsu/dem_studies/cone.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <sstream>
#include <thread>

#include "ntsu/field_data/cards.hpp"
#include "ntsu/field_data/cone_target.hpp"
#include "ntsu/field_data/dem_params.hpp"
#include "ntsu/field_data/files.hpp"
#include "ntsu/soil_surrogate/dem/vtk.hpp"
#include "ntsu/support/checkpoint.hpp"
#include "ntsu/support/interrupt.hpp"
#include "ntsu/support/progress.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/run/resolve.hpp"

namespace ntsu::studies {
namespace fs = std::filesystem;
namespace dem = soil_surrogate::dem;
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// The parameters, the test set-up and their record.
struct DemInputs {
  dem::DemParams params;
  dem::ConeTestSetup setup;
  Json json;
  int threads = 1;
};

Json params_json(const dem::DemParams& p) {
  Json j;
  j["particle_radius_mm"] = p.particle_radius_m * 1e3;
  j["contact_radius_mm"] = p.contact_radius_m * 1e3;
  j["radius_spread"] = {p.radius_spread_min_factor, p.radius_spread_max_factor};
  for (auto [name, m] : {std::pair{"soil", &p.soil}, std::pair{"steel", &p.steel}})
    j[name] = {{"density_kg_per_m3", m->density_kg_per_m3}, {"shear_modulus_Pa", m->shear_modulus_Pa},
               {"poisson_ratio", m->poisson_ratio}};
  for (auto [name, c] : {std::pair{"soil_soil", &p.soil_soil}, std::pair{"soil_steel", &p.soil_steel}})
    j[name] = {{"restitution", c->restitution}, {"static_friction", c->static_friction},
               {"rolling_friction", c->rolling_friction}};
  j["bond"] = {{"normal_stiffness_per_area_N_per_m3", p.bond.normal_stiffness_per_area_N_per_m3},
               {"shear_stiffness_per_area_N_per_m3", p.bond.shear_stiffness_per_area_N_per_m3},
               {"critical_normal_stress_Pa", p.bond.critical_normal_stress_Pa},
               {"critical_shear_stress_Pa", p.bond.critical_shear_stress_Pa},
               {"disc_radius_factor", p.bond.disc_radius_factor},
               {"scale", p.bond.scale}};
  j["time_step_s"] = p.time_step_s;
  j["gravity_m_per_s2"] = p.gravity_m_per_s2;
  if (p.rolling_model != dem::RollingModel::epsd2) j["rolling_model"] = dem::rolling_model_name(p.rolling_model);
  return j;
}

Json setup_json(const dem::ConeTestSetup& s) {
  Json j;
  j["bin_mm"] = {(s.box.x_max_m - s.box.x_min_m) * 1e3, (s.box.y_max_m - s.box.y_min_m) * 1e3,
                 (s.box.z_max_m - s.box.z_min_m) * 1e3};
  j["particles"] = s.particles;
  j["seed"] = s.seed;
  j["cone_included_angle_deg"] = s.cone_included_angle_deg;
  j["cone_base_diameter_mm"] = s.cone_base_diameter_m * 1e3;
  j["cone_speed_mm_per_s"] = s.cone_speed_m_per_s * 1e3;
  j["max_depth_mm"] = s.max_depth_m * 1e3;
  j["settle_s"] = {s.settle_min_s, s.settle_max_s};
  j["settle_energy_fraction"] = s.settle_energy_fraction;
  j["record_interval_mm"] = s.record_interval_m * 1e3;
  j["smoothing_window_mm"] = s.smoothing_window_m * 1e3;
  return j;
}

DemInputs resolve(const DemInputOptions& o, std::uint64_t seed) {
  DemInputs in;
  in.threads = resolve_dem_threads(o.threads);
  std::optional<field_data::DemParamsFile> file;
  if (o.params_file) {
    file = field_data::load_dem_params(*o.params_file);
    in.params = file->params;
    in.json["params_file"] = o.params_file->string();
  } else {
    in.params = field_data::soil_set_params(o.set);  // at the set's calibrated bond scale
    in.json["set"] = o.set;
  }
  if (o.bond_scale) {
    in.params.bond.scale = *o.bond_scale;
    in.json["bond_scale_option"] = *o.bond_scale;
  }
  const std::string source = o.params_file ? o.params_file->string() : "set " + o.set;
  auto problems = in.params.validate();
  for (auto& p : problems) {
    if (!o.bond_scale) continue;
    for (auto at = p.find("bond.scale"); at != std::string::npos; at = p.find("bond.scale", at + 12))
      p.replace(at, 10, "--bond-scale");
  }
  if (!problems.empty()) throw InputError(join_problems("invalid DEM parameters (" + source + "):", problems));

  dem::ConeTestSetup& s = in.setup;
  s.seed = seed;
  if (o.bin_mm) {
    if (o.bin_mm->size() != 3) throw InputError("--bin: expected LENGTHxWIDTHxHEIGHT in mm");
    for (double v : *o.bin_mm)
      if (!(v > 0.0 && v <= 10000.0)) throw InputError(fmt::format("--bin: every size must be in (0, 10000] mm (got {})", v));
    s.box.x_min_m = -0.5e-3 * (*o.bin_mm)[0];
    s.box.x_max_m = 0.5e-3 * (*o.bin_mm)[0];
    s.box.y_min_m = -0.5e-3 * (*o.bin_mm)[1];
    s.box.y_max_m = 0.5e-3 * (*o.bin_mm)[1];
    s.box.z_min_m = 0.0;
    s.box.z_max_m = 1e-3 * (*o.bin_mm)[2];
  } else if (file && file->bin) {
    s.box = *file->bin;
  }
  if (o.particles && o.bed_height_mm) throw InputError("give either --particles or --bed-height, not both");
  std::string count_key = "test.particles";
  if (o.particles) {
    s.particles = *o.particles;
    count_key = "--particles";
  } else if (o.bed_height_mm) {
    if (!(*o.bed_height_mm > 0.0 && *o.bed_height_mm < 1e4))
      throw InputError(fmt::format("--bed-height: must be in (0, 10000) mm (got {})", *o.bed_height_mm));
    s.particles = dem::particles_for_bed_height(in.params, s.box, 1e-3 * *o.bed_height_mm);
    count_key = "--bed-height";
    in.json["bed_height_option_mm"] = *o.bed_height_mm;
  } else if (file && file->particles) {
    s.particles = *file->particles;
  }
  if (o.max_depth_mm) {
    if (!(*o.max_depth_mm > 0.0 && *o.max_depth_mm <= 1000.0))
      throw InputError(fmt::format("--max-depth: must be in (0, 1000] mm (got {})", *o.max_depth_mm));
    s.max_depth_m = 1e-3 * *o.max_depth_mm;
  }
  auto sp = s.validate(in.params);
  for (auto& p : sp) {
    if (p.rfind("test.particles", 0) == 0) p = count_key + p.substr(14);
    if (p.rfind("test.bin", 0) == 0) p = "--bin" + p.substr(8);
    if (p.rfind("test.max_depth_mm", 0) == 0) p = "--max-depth" + p.substr(17);
  }
  if (!sp.empty()) throw InputError(join_problems("invalid cone-test set-up:", sp));
  in.json["params"] = params_json(in.params);
  in.json["test"] = setup_json(s);
  return in;
}

std::string phase_label(const dem::ConeTest& t) {
  if (t.phase() == dem::ConePhase::settling) return fmt::format("settling {:.2f} s", t.engine().time_s());
  const auto& s = t.samples();
  return fmt::format("cone at {:.1f} mm, {} bonds broken", s.empty() ? -99.0 : s.back().depth_m * 1e3,
                     t.engine().counters().bonds_broken);
}

std::string checkpoint_bytes(const dem::ConeTest& t) {
  std::ostringstream out(std::ios::binary);
  t.save(out);
  return out.str();
}

std::string cone_csv(const dem::ConeIndexCurve& c, const std::vector<dem::ConeSample>& samples, const Json& inputs,
                     std::uint64_t seed) {
  std::string out = fmt::format("# ntsu {} cone; seed {}\n# inputs: {}\n", ntsu_version(), seed, inputs.dump());
  out += "depth_mm,ci_MPa,ci_smoothed_MPa,tip_force_N,shaft_force_N\n";
  for (std::size_t k = 0; k < samples.size(); ++k)
    out += fmt::format("{:.4f},{:.6g},{:.6g},{:.6g},{:.6g}\n", c.depth_mm[k], c.ci_MPa[k], c.ci_smoothed_MPa[k],
                       samples[k].tip_force_N, samples[k].shaft_force_N);
  return out;
}

std::string reading_key(double depth_mm) { return fmt::format("ci_{}mm_MPa", static_cast<int>(std::lround(depth_mm))); }

/// A finished cone test of `ntsu calibrate`, kept with its inputs: its samples, or none when the
/// record is missing, damaged or made with other inputs (the test is then run again).
std::optional<std::vector<dem::ConeSample>> reuse_cone_record(const fs::path& file, const Json& inputs) {
  const std::optional<Json> j = read_finished_record(file, inputs, "cone-test record");
  if (!j) return std::nullopt;
  try {
    std::vector<dem::ConeSample> samples;
    for (const auto& x : j->at("samples")) samples.push_back({x.at(0).get<double>(), x.at(1).get<double>(), x.at(2).get<double>()});
    if (samples.empty()) return std::nullopt;
    return samples;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

/// The cone test under way that an interrupted `ntsu calibrate` left, when it is this one; none
/// when there is none, or it is another test's or damaged (this one then starts afresh).
std::optional<dem::ConeTest> resume_cone_checkpoint(const CheckpointFiles& f, const Json& inputs, int threads) {
  std::error_code ec;
  if (!fs::exists(f.record, ec)) return std::nullopt;
  try {
    const std::string bytes = load_checkpoint(f, nlohmann::json(inputs));
    std::istringstream bi(bytes, std::ios::binary);
    dem::ConeTest t = dem::ConeTest::load(bi, threads);
    if (bi.peek() != std::char_traits<char>::eof()) return std::nullopt;
    return t;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

struct ConeRun {
  bool finished = false;
  std::uint64_t steps_run = 0;
  double wall_s = 0.0;
};

}  // namespace

int resolve_dem_threads(int t) {
  if (t < 0) throw InputError(fmt::format("threads: must be >= 1, or 0 for every core (got {})", t));
  if (t == 0) return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return t;
}

ConeReport run_cone(const ConeOptions& o) {
  const DemInputs in = resolve(o.dem, o.seed);
  check_output_directory(o.out_dir);
  const CheckpointFiles checkpoint{o.out_dir / "checkpoint.bin", o.out_dir / "checkpoint.json"};
  check_resume(checkpoint, o.resume, "cone test");

  std::optional<dem::ConeTest> test;
  if (o.resume) {
    const std::string bytes = load_checkpoint(checkpoint, nlohmann::json(in.json));
    std::istringstream bi(bytes, std::ios::binary);
    try {
      test.emplace(dem::ConeTest::load(bi, in.threads));
    } catch (const std::exception& e) {
      throw InputError(checkpoint.state.string() + ": " + e.what());
    }
    if (bi.peek() != std::char_traits<char>::eof())
      throw InputError(checkpoint.state.string() + ": damaged: bytes after the saved state");
  } else {
    test.emplace(in.params, in.setup, in.threads);
  }
  dem::ConeTest& t = *test;

  const SignalGuard signals(o.handle_signals);
  ProgressBar bar("ntsu cone", o.progress);
  const auto t0 = Clock::now();
  auto last_checkpoint = t0;
  const std::uint64_t start_steps = t.engine().counters().steps;
  bool interrupted = false;
  const auto save = [&] { save_checkpoint(checkpoint, nlohmann::json(in.json), checkpoint_bytes(t)); };
  const auto snapshot = [&] {
    const std::uint64_t step = t.engine().counters().steps;
    const std::string title = fmt::format("ntsu {} cone seed {} step {} t={:.5f} s", ntsu_version(), o.seed, step, t.engine().time_s());
    std::vector<std::pair<std::string, std::string>> files{
        {fmt::format("particles_{:07d}.vtk", step), dem::particles_vtk(t.engine(), title)}};
    const std::string cone = dem::penetrometer_vtk(t.engine(), title);
    if (!cone.empty()) files.emplace_back(fmt::format("penetrometer_{:07d}.vtk", step), cone);
    write_files_atomically(o.out_dir / "vtk", files);
  };
  if (o.vtk_every > 0 && t.engine().counters().steps == 0) snapshot();

  while (t.phase() != dem::ConePhase::done) {
    std::uint64_t chunk = 200;
    const std::uint64_t step = t.engine().counters().steps;
    if (o.vtk_every > 0) chunk = std::min(chunk, o.vtk_every - step % o.vtk_every);
    if (o.stop_after_steps) chunk = std::min(chunk, start_steps + *o.stop_after_steps - step);
    if (chunk > 0) t.advance(chunk);
    const std::uint64_t now = t.engine().counters().steps;
    if (o.vtk_every > 0 && now % o.vtk_every == 0) snapshot();
    if (bar.enabled()) bar.update(t.progress(), phase_label(t));
    if (t.phase() == dem::ConePhase::done) break;
    if (signals.triggered() || (o.stop_after_steps && now - start_steps >= *o.stop_after_steps)) {
      interrupted = true;
      break;
    }
    if (std::chrono::duration<double>(Clock::now() - last_checkpoint).count() >= o.checkpoint_every_s) {
      save();
      last_checkpoint = Clock::now();
    }
  }
  const double wall = seconds_since(t0);
  const std::uint64_t steps = t.engine().counters().steps - start_steps;
  const double pss = wall > 0 ? static_cast<double>(steps) * static_cast<double>(t.engine().particle_count()) / wall : 0.0;
  if (bar.enabled()) bar.update(t.progress(), phase_label(t));
  bar.finish();

  ConeReport rep;
  if (interrupted) {
    save();
    rep.interrupted = true;
    rep.summary_text = fmt::format(
        "ntsu cone: interrupted at {:.0f}% ({}); checkpoint saved in {}\n  continue with the same command and --resume\n",
        100.0 * t.progress(), phase_label(t), checkpoint.state.string());
    return rep;
  }

  rep.curve = dem::cone_index_curve(t.samples(), t.cone_base_area_m2(), t.setup().smoothing_window_m, t.setup().max_depth_m);
  const auto& c = rep.curve;
  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "cone";
  j["seed"] = o.seed;
  j["inputs"] = in.json;
  for (std::size_t k = 0; k < c.reading_depth_mm.size(); ++k) j[reading_key(c.reading_depth_mm[k])] = c.reading_ci_MPa[k];
  j[fmt::format("ci_mean_0_{}mm_MPa", static_cast<int>(std::lround(t.setup().max_depth_m * 1e3)))] = c.mean_0_100mm_MPa;
  j["ci_fluctuation_cv"] = c.fluctuation_cv;
  j["ci_fluctuation_correlation_mm"] = c.fluctuation_correlation_mm;
  j["bed_height_mm"] = (t.bed_surface_m() - t.setup().box.z_min_m) * 1e3;
  j["particles"] = t.engine().particle_count();
  j["bonds_formed"] = t.engine().counters().bonds_formed;
  j["bonds_broken"] = t.engine().counters().bonds_broken;
  j["settle_time_s"] = t.settle_time_s();
  j["settled_to_rest"] = t.settled_to_rest();
  j["settled_kinetic_energy_J"] = t.settled_kinetic_energy_J();
  j["steps"] = t.engine().counters().steps;
  j["simulated_time_s"] = t.engine().time_s();
  j["performance"] = {{"threads", in.threads},
                      {"resumed", o.resume},
                      {"wall_time_s", wall},
                      {"steps_this_session", steps},
                      {"particle_steps_per_s", pss},
                      {"neighbour_rebuilds", t.engine().counters().neighbour_rebuilds}};
  write_files_atomically(o.out_dir, {{"cone_index.csv", cone_csv(c, t.samples(), in.json, o.seed)},
                                     {"summary.json", j.dump(2) + "\n"}});
  remove_checkpoint(checkpoint);

  std::string text = fmt::format("ntsu cone: {} particles, bed {:.1f} mm ({}), {} bonds formed, {} broken\n",
                                 t.engine().particle_count(), (t.bed_surface_m() - t.setup().box.z_min_m) * 1e3,
                                 t.settled_to_rest() ? fmt::format("at rest after {:.2f} s", t.settle_time_s())
                                                     : fmt::format("NOT at rest after {:.2f} s", t.settle_time_s()),
                                 t.engine().counters().bonds_formed, t.engine().counters().bonds_broken);
  text += "  cone index (MPa, mean over +-2.5 mm):";
  for (std::size_t k = 0; k < c.reading_depth_mm.size(); ++k)
    text += fmt::format("  {:.0f} mm {:.4f}", c.reading_depth_mm[k], c.reading_ci_MPa[k]);
  text += fmt::format("\n  mean 0-{:.0f} mm {:.4f} MPa; raw fluctuation cv {:.2f}, correlation {:.1f} mm\n",
                      t.setup().max_depth_m * 1e3, c.mean_0_100mm_MPa, c.fluctuation_cv, c.fluctuation_correlation_mm);
  text += fmt::format("  {} steps in {:.1f} s on {} thread(s): {:.3g} particle-steps/s\n  wrote {}/cone_index.csv, summary.json\n",
                      steps, wall, in.threads, pss, o.out_dir.string());
  rep.summary_text = text;
  return rep;
}

// ---- calibrate -----------------------------------------------------------------------------

CalibrateReport run_calibrate(const CalibrateOptions& o) {
  if (o.seeds < 1 || o.seeds > 100) throw InputError(fmt::format("--seeds: must be in [1, 100] (got {})", o.seeds));
  const dem::CalibrationTarget target = field_data::load_cone_target(o.target);
  DemInputs in = resolve(o.dem, o.first_seed);
  const double max_target_depth = target.depth_mm.back();
  if (max_target_depth > in.setup.max_depth_m * 1e3 + 1e-9)
    throw InputError(fmt::format("{}: the target goes to {} mm, deeper than the test's {} mm (--max-depth)",
                                            o.target.string(), max_target_depth, in.setup.max_depth_m * 1e3));
  if (o.out_card && in.setup.max_depth_m < 0.1 - 1e-12)
    throw InputError(fmt::format("--out: a soil card needs the profile to 100 mm; the test goes to {} mm (--max-depth)",
                                            in.setup.max_depth_m * 1e3));
  if (o.out_card) check_output_directory(o.out_card->parent_path().empty() ? fs::path(".") : o.out_card->parent_path());
  if (o.report_dir) check_output_directory(*o.report_dir);
  // The card whose force laws the new card keeps, resolved and checked as a run's soil card is.
  SimulateOptions base_run;
  base_run.soil_card = o.base_card;
  const soil_surrogate::SoilCard base = resolve_run_base(base_run).soil;

  // the scale range the time step allows (the bond step shrinks as 1/sqrt(scale))
  dem::CalibrationSettings search = o.search;
  {
    dem::DemParams unit = in.params;
    unit.bond.scale = 1.0;
    const double bond_dt = dem::bond_time_step_s(unit);
    if (std::isfinite(bond_dt)) {
      const double s_max = std::pow(dem::kMaxBondFraction * bond_dt / in.params.time_step_s, 2.0);
      search.max_scale = std::min(search.max_scale, s_max);
    }
    search.initial_scale = std::clamp(in.params.bond.scale, search.min_scale, search.max_scale);
  }

  // one settled, unbonded packing per seed, reused for every scale; made when a cone test first needs it
  const SignalGuard signals(o.handle_signals);
  ProgressBar bar("ntsu calibrate", o.progress);
  const auto t0 = Clock::now();
  dem::DemParams unbonded = in.params;
  unbonded.bond.normal_stiffness_per_area_N_per_m3 = unbonded.bond.shear_stiffness_per_area_N_per_m3 = 0.0;
  std::vector<std::optional<dem::ConeTest>> beds(o.seeds);
  std::uint64_t steps_run = 0;  // DEM steps of this process (--stop-after-steps)
  const auto stop_now = [&] { return signals.triggered() || (o.stop_after_steps && steps_run >= *o.stop_after_steps); };
  const auto packing = [&](std::uint64_t k) -> const dem::ConeTest* {
    if (!beds[k]) {
      dem::ConeTestSetup s = in.setup;
      s.seed = o.first_seed + k;
      dem::ConeTest& b = beds[k].emplace(unbonded, s, in.threads);
      while (b.phase() == dem::ConePhase::settling) {
        steps_run += b.advance(200);
        if (bar.enabled()) bar.update(0.0, fmt::format("packing {} of {}: {}", k + 1, o.seeds, phase_label(b)));
        if (stop_now()) return nullptr;
      }
    }
    return &*beds[k];
  };
  // the records of finished cone tests, and the checkpoint of the one under way (with --report)
  const std::optional<fs::path> records = o.report_dir ? std::optional(*o.report_dir / "cone_tests") : std::nullopt;
  const std::optional<CheckpointFiles> running =
      records ? std::optional(CheckpointFiles{*records / "running.bin", *records / "running.json"}) : std::nullopt;
  const auto test_inputs = [&](double scale, std::uint64_t seed) {
    dem::DemParams p = in.params;
    p.bond.scale = scale;
    dem::ConeTestSetup s = in.setup;
    s.seed = seed;
    return Json{{"params", params_json(p)}, {"test", setup_json(s)}};
  };
  int evaluation = 0;
  std::size_t reused = 0, resumed = 0;
  std::string stopped_in;  // the test under way when interrupted
  bool test_saved = false;  // ... and its checkpoint saved
  const auto profiles = [&](double scale) -> std::vector<dem::ConeIndexCurve> {
    ++evaluation;
    std::vector<dem::ConeIndexCurve> curves;
    dem::BondParams bond = in.params.bond;
    bond.scale = scale;
    for (std::uint64_t k = 0; k < o.seeds; ++k) {
      const std::uint64_t seed = o.first_seed + k;
      const Json inputs = test_inputs(scale, seed);
      const std::string name = fmt::format("scale_{}_seed_{}.json", scale, seed);
      std::optional<std::vector<dem::ConeSample>> samples;
      if (records) samples = reuse_cone_record(*records / name, inputs);
      if (samples) {
        ++reused;
      } else {
        std::optional<dem::ConeTest> test;
        if (running) test = resume_cone_checkpoint(*running, inputs, in.threads);
        if (test) {
          ++resumed;
        } else {
          const dem::ConeTest* bed = packing(k);
          if (!bed) {
            stopped_in = fmt::format("packing {} of {}", k + 1, o.seeds);
            return {};
          }
          test.emplace(*bed, bond);
        }
        dem::ConeTest& t = *test;
        auto last_checkpoint = Clock::now();
        while (t.phase() != dem::ConePhase::done) {
          std::uint64_t chunk = 200;
          if (o.stop_after_steps) chunk = std::min(chunk, *o.stop_after_steps - std::min(steps_run, *o.stop_after_steps));
          if (chunk > 0) steps_run += t.advance(chunk);
          if (bar.enabled()) {
            const double frac = (static_cast<double>(evaluation - 1) + (static_cast<double>(k) + t.progress()) / static_cast<double>(o.seeds)) /
                                static_cast<double>(search.max_evaluations);
            bar.update(std::min(1.0, frac), fmt::format("evaluation {} (scale {:.4g}), seed {}: {}", evaluation, scale, seed, phase_label(t)));
          }
          if (t.phase() == dem::ConePhase::done) break;
          if (stop_now()) {
            if (running) save_checkpoint(*running, nlohmann::json(inputs), checkpoint_bytes(t));
            test_saved = running.has_value();
            stopped_in = fmt::format("evaluation {} (scale {:.5g}), seed {}, {}", evaluation, scale, seed, phase_label(t));
            return {};
          }
          if (running && seconds_since(last_checkpoint) >= o.checkpoint_every_s) {
            save_checkpoint(*running, nlohmann::json(inputs), checkpoint_bytes(t));
            last_checkpoint = Clock::now();
          }
        }
        samples = t.samples();
        if (records) {
          Json rec = {{"ntsu_version", ntsu_version()}, {"inputs", inputs}, {"status", "ok"}, {"samples", Json::array()}};
          for (const auto& x : *samples) rec["samples"].push_back({x.depth_m, x.tip_force_N, x.shaft_force_N});
          write_files_atomically(*records, {{name, rec.dump() + "\n"}});
          remove_checkpoint(*running);
        }
      }
      curves.push_back(dem::cone_index_curve(*samples, dem::cone_base_area_m2(in.setup), in.setup.smoothing_window_m,
                                             in.setup.max_depth_m));
    }
    return curves;
  };
  const dem::CalibrationResult r = dem::calibrate_bond_scale(target, profiles, search);
  bar.update(1.0, r.stopped ? "interrupted" : "done");
  bar.finish();
  if (r.stopped) {
    CalibrateReport rep;
    rep.interrupted = true;
    rep.text = records ? fmt::format("ntsu calibrate: interrupted in {}, after {} finished evaluation(s); the finished cone tests are "
                                     "kept in {}{}\n  continue with the same command\n",
                                     stopped_in, r.evaluations.size(), records->string(),
                                     test_saved ? ", the one under way as a checkpoint there" : " (a packing is made again)")
                       : fmt::format("ntsu calibrate: interrupted in {}, after {} finished evaluation(s); nothing was kept "
                                     "(--report DIR keeps every finished cone test and the one under way, for the same command to continue)\n",
                                     stopped_in, r.evaluations.size());
    return rep;
  }

  const auto& best = r.best_evaluation();
  // the card's profile: the mean over seeds every 10 mm
  std::vector<double> depth_m, ci_Pa;
  for (double d = 0.0; d <= in.setup.max_depth_m * 1e3 + 1e-9; d += 10.0) {
    double s = 0.0;
    for (const auto& c : best.curves) s += dem::smoothed_at(c, d);
    depth_m.push_back(d * 1e-3);
    ci_Pa.push_back(s / static_cast<double>(best.curves.size()) * 1e6);
  }
  double mean_seed = 0.0, var_seed = 0.0;
  for (double v : best.seed_mean_0_100mm_MPa) mean_seed += v;
  mean_seed /= static_cast<double>(best.seed_mean_0_100mm_MPa.size());
  for (double v : best.seed_mean_0_100mm_MPa) var_seed += (v - mean_seed) * (v - mean_seed);
  const double cv_seed = best.seed_mean_0_100mm_MPa.size() > 1
                             ? std::sqrt(var_seed / static_cast<double>(best.seed_mean_0_100mm_MPa.size() - 1)) / mean_seed
                             : std::numeric_limits<double>::quiet_NaN();
  double fluct_cv = 0.0, fluct_corr = 0.0;
  for (const auto& c : best.curves) {
    fluct_cv += c.fluctuation_cv / static_cast<double>(best.curves.size());
    fluct_corr += c.fluctuation_correlation_mm / static_cast<double>(best.curves.size());
  }

  const std::string outcome = o.fixed_scale  ? std::string("the given scale only (no search)")
                              : r.converged ? fmt::format("converged (|L - 1| < {})", search.tolerance)
                                            : std::string("NOT converged");
  std::string text = fmt::format("ntsu calibrate: target {} ({} depths), {} packing(s) of {} particles, {} evaluation(s), {}\n",
                                 o.target.string(), target.depth_mm.size(), o.seeds, in.setup.particles, r.evaluations.size(),
                                 outcome);
  text += "  eval  bond scale   level L   rms error (MPa)   mean CI per seed (MPa)\n";
  for (std::size_t k = 0; k < r.evaluations.size(); ++k) {
    const auto& e = r.evaluations[k];
    std::string seeds;
    for (double v : e.seed_mean_0_100mm_MPa) seeds += fmt::format(" {:.4f}", v);
    text += fmt::format("  {:4d}  {:10.5g}  {:8.4f}  {:16.4f}  {}{}\n", k + 1, e.scale, e.level, e.rms_error_MPa, seeds,
                        k == r.best ? "   <- best" : "");
  }
  text += fmt::format("  best scale {:.5g} (bond stiffness {:.4g} N/m3, strength {:.4g} Pa)\n", best.scale,
                      best.scale * in.params.bond.normal_stiffness_per_area_N_per_m3,
                      best.scale * in.params.bond.critical_normal_stress_Pa);
  text += "  depth (mm)  target  mean  sd over seeds (MPa)\n";
  for (std::size_t k = 0; k < target.depth_mm.size(); ++k)
    text += fmt::format("  {:9.1f}  {:.4f}  {:.4f}  {:.4f}\n", target.depth_mm[k], target.ci_MPa[k], best.ci_mean_MPa[k], best.ci_sd_MPa[k]);
  text += fmt::format("  between-seed cv of the 0-{:.0f} mm mean {:.3f}; raw cone-force fluctuation cv {:.2f}, correlation {:.1f} mm\n",
                      in.setup.max_depth_m * 1e3, cv_seed, fluct_cv, fluct_corr);
  text += fmt::format("  {:.0f} s", seconds_since(t0));
  if (reused + resumed > 0)
    text += fmt::format("; {} cone test(s) read from the records in {}{}", reused, records->string(),
                        resumed > 0 ? fmt::format(", {} continued from its checkpoint", resumed) : std::string());
  text += "\n";

  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "calibrate";
  j["target"] = o.target.string();
  j["target_profile"] = {{"depth_mm", target.depth_mm}, {"ci_MPa", target.ci_MPa}};
  j["seeds"] = {o.first_seed, o.first_seed + o.seeds - 1};
  j["inputs"] = in.json;
  j["converged"] = r.converged;
  j["fixed_scale"] = o.fixed_scale;
  j["best_scale"] = best.scale;
  Json evals = Json::array();
  for (const auto& e : r.evaluations)
    evals.push_back({{"scale", e.scale}, {"level", e.level}, {"rms_error_MPa", e.rms_error_MPa},
                     {"ci_mean_MPa", e.ci_mean_MPa}, {"ci_sd_MPa", e.ci_sd_MPa}, {"seed_mean_0_100mm_MPa", e.seed_mean_0_100mm_MPa}});
  j["evaluations"] = evals;
  j["between_seed_cv"] = std::isfinite(cv_seed) ? Json(cv_seed) : Json(nullptr);
  j["cone_force_fluctuation_cv"] = fluct_cv;
  j["cone_force_fluctuation_correlation_mm"] = fluct_corr;

  std::vector<std::pair<fs::path, std::string>> writes;
  if (o.report_dir) {
    std::string csv = fmt::format("# ntsu {} calibrate; seeds {}-{}\n# inputs: {}\ndepth_mm,ci_mean_MPa", ntsu_version(),
                                  o.first_seed, o.first_seed + o.seeds - 1, in.json.dump());
    for (std::size_t k = 0; k < best.curves.size(); ++k) csv += fmt::format(",ci_seed{}_MPa", o.first_seed + k);
    csv += "\n";
    for (double d = -10.0; d <= in.setup.max_depth_m * 1e3 + 1e-9; d += 1.0) {
      double s = 0.0;
      std::string cells;
      for (const auto& c : best.curves) {
        const double v = dem::smoothed_at(c, d);
        s += v;
        cells += fmt::format(",{:.6g}", v);
      }
      csv += fmt::format("{:.1f},{:.6g}{}\n", d, s / static_cast<double>(best.curves.size()), cells);
    }
    write_files_atomically(*o.report_dir, {{"calibration.json", j.dump(2) + "\n"}, {"profiles.csv", csv}});
    text += fmt::format("  wrote {}/calibration.json, profiles.csv\n", o.report_dir->string());
  }
  if (o.out_card) {
    soil_surrogate::SoilCard card = base;
    card.name = o.card_name.empty() ? o.out_card->stem().string() : o.card_name;
    card.status = o.fixed_scale ? "DEM cone test" : r.converged ? "DEM-calibrated" : "DEM-calibrated (not converged)";
    card.cone_index = soil_surrogate::ConeIndexProfile(depth_m, ci_Pa);
    const double dem_mean_MPa = card.cone_index.mean_to(in.setup.max_depth_m) * 1e-6;
    std::string normalized;
    if (o.normalize_profile) {
      std::vector<double> td, tc;
      for (std::size_t k = 0; k < target.depth_mm.size(); ++k) {
        td.push_back(target.depth_mm[k] * 1e-3);
        tc.push_back(target.ci_MPa[k] * 1e6);
      }
      const double factor = soil_surrogate::ConeIndexProfile(td, tc).mean_to(in.setup.max_depth_m) /
                            card.cone_index.mean_to(in.setup.max_depth_m);
      card.cone_index = card.cone_index.scaled(factor);
      normalized = fmt::format("; the DEM's profile (mean {:.4f} MPa) scaled by {:.4f} to the target's mean", dem_mean_MPa, factor);
      text += fmt::format("  the card's profile: the DEM's (mean {:.4f} MPa) scaled by {:.4f} to the target's mean\n", dem_mean_MPa, factor);
    }
    card.nominal_cone_index_Pa = 0.0;
    for (double v : target.ci_MPa) card.nominal_cone_index_Pa += v * 1e6 / static_cast<double>(target.ci_MPa.size());
    if (std::isfinite(cv_seed)) card.heterogeneity.coefficient_of_variation = cv_seed;
    const std::string source = o.dem.params_file ? o.dem.params_file->string() : "the study's set " + o.dem.set;
    card.provenance = fmt::format(
        "ntsu {} calibrate: cone-index profile = mean of {} virtual cone tests (seeds {}-{}, {} particles, bin {:.0f}x{:.0f} mm) of {} "
        "at bond scale {:.5g} ({} {}: level {:.4f}, rms {:.4f} MPa, {} evaluation(s){}){}; heterogeneity cv = between-seed cv of the "
        "0-100 mm mean{}; correlation length and force-law coefficients from {} ({})",
        ntsu_version(), o.seeds, o.first_seed, o.first_seed + o.seeds - 1, in.setup.particles,
        (in.setup.box.x_max_m - in.setup.box.x_min_m) * 1e3, (in.setup.box.y_max_m - in.setup.box.y_min_m) * 1e3, source,
        best.scale, o.fixed_scale ? "given; against" : "fit to", o.target.filename().string(), best.level, best.rms_error_MPa,
        r.evaluations.size(), o.fixed_scale || r.converged ? "" : ", NOT converged", normalized,
        std::isfinite(cv_seed) ? "" : " (one seed: kept from the base card)",
        o.base_card ? o.base_card->string() : "the built-in card", base.name);
    if (const auto problems = card.validate(); !problems.empty())
      throw std::runtime_error(join_problems("the calibrated card would be invalid:", problems));
    const std::string header = fmt::format(
        "ntsu soil card made by `ntsu calibrate` (mini-DEM cone test, MODEL.md section 7).\n"
        "DEM statistics: raw cone-force fluctuation cv {:.3f} with a depth correlation of {:.1f} mm (particle scale);\n"
        "between-seed cv of the 0-100 mm mean {:.3f}. Every key is required; unknown keys are refused.",
        fluct_cv, fluct_corr, cv_seed);
    const fs::path dir = o.out_card->parent_path().empty() ? fs::path(".") : o.out_card->parent_path();
    write_files_atomically(dir, {{o.out_card->filename().string(), field_data::format_soil_card(card, header)}});
    text += fmt::format("  wrote the soil card {}\n", o.out_card->string());
  }
  return {text, false};
}

// ---- bench ---------------------------------------------------------------------------------

std::string run_dem_bench(const DemBenchOptions& o) {
  if (o.threads.empty()) throw InputError("--threads: give at least one thread count");
  for (int t : o.threads)
    if (t < 1 || t > 256) throw InputError(fmt::format("--threads: every count must be in [1, 256] (got {})", t));
  dem::DemParams p;  // the study's materials, no bonds: the peer engines' unbonded bed
  p.bond.normal_stiffness_per_area_N_per_m3 = p.bond.shear_stiffness_per_area_N_per_m3 = 0.0;
  dem::ConeTestSetup s;
  s.particles = o.particles;
  if (const auto problems = s.validate(p); !problems.empty())
    throw InputError(join_problems("invalid bench set-up:", problems));

  Json j;
  j["ntsu_version"] = ntsu_version();
  j["particles"] = o.particles;
  j["phases"] = Json::array();
  std::string text = fmt::format("ntsu bench --dem: {} particles, unbonded, 300 x 300 x 600 mm bin, dt {} s\n", o.particles, p.time_step_s);
  text += "  phase        threads  steps   wall (s)   particle-steps/s\n";
  // the penetration bed: settled once (untimed), then every thread count starts from a copy
  std::optional<dem::ConeTest> settled;
  for (const char* phase : {"settling", "penetration"}) {
    for (int threads : o.threads) {
      double wall = 0.0;
      std::uint64_t steps = 0;
      if (std::string(phase) == "settling") {
        dem::ConeTest t(p, s, threads);
        const auto t0 = Clock::now();
        t.engine().step(o.settle_steps);
        wall = seconds_since(t0);
        steps = o.settle_steps;
      } else {
        if (!settled) {
          settled.emplace(p, s, threads);
          settled->settle();
        }
        dem::ConeTest t = *settled;
        t.engine().set_threads(threads);
        const auto t0 = Clock::now();
        t.advance(o.penetration_steps);
        wall = seconds_since(t0);
        steps = o.penetration_steps;
      }
      const double pss = static_cast<double>(steps) * static_cast<double>(o.particles) / wall;
      j["phases"].push_back({{"phase", phase}, {"threads", threads}, {"steps", steps}, {"wall_s", wall}, {"particle_steps_per_s", pss}});
      text += fmt::format("  {:<12} {:7d}  {:6d}  {:9.2f}   {:.3e}\n", phase, threads, steps, wall, pss);
    }
  }
  if (o.json) {
    const fs::path dir = o.json->parent_path().empty() ? fs::path(".") : o.json->parent_path();
    check_output_directory(dir);
    write_files_atomically(dir, {{o.json->filename().string(), j.dump(2) + "\n"}});
  }
  return text;
}

}  // namespace ntsu::studies
