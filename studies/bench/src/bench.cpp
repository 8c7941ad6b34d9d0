#include "ntsu/bench/bench.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <regex>
#include <system_error>
#include <filesystem>

#include <sys/resource.h>

#include "ntsu/doe/sweep.hpp"
#include "ntsu/errors.hpp"
#include "ntsu/field_data/files.hpp"
#include "ntsu/support/jobs.hpp"
#include "ntsu/support/mpi.hpp"
#include "ntsu/support/process.hpp"
#include "ntsu/run/commands.hpp"
#include "ntsu/run/dem_run.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/sensitivity/study.hpp"
#include "ntsu/soil_surrogate/surrogate_soil.hpp"

namespace ntsu::studies {
namespace {
using Clock = std::chrono::steady_clock;

/// The MPI sweep (issue 13): an LHS of b.mpi_samples runs by `mpirun -n 1` and `-n 2` (one thread
/// per rank), each a child process; the sweep's own wall time (its summary line) is compared, so
/// mpirun's start-up is not counted.
std::string mpi_bench(const BenchOptions& b, const std::filesystem::path& tmp) {
  namespace fs = std::filesystem;
  if (!mpi::built()) return "  mpi: not built (no MPI found at configure time: install libopenmpi-dev, NTSU_MPI=ON)\n";
  if (b.ntsu_executable.empty()) return "  mpi: not timed (no ntsu executable to launch under mpirun)\n";
  auto sweep = [&](int ranks) {
    const fs::path out = tmp / fmt::format("mpi-{}", ranks), log = tmp / fmt::format("mpi-{}.out", ranks),
                   err = tmp / fmt::format("mpi-{}.err", ranks);
    fs::create_directories(tmp);
    std::vector<std::string> argv{"mpirun", "-n", std::to_string(ranks), "--oversubscribe"};
    if (::geteuid() == 0) argv.emplace_back("--allow-run-as-root");
    argv.push_back(b.ntsu_executable.string());
    for (const char* a : {"doe", "--design", "lhs", "--jobs", "1", "--no-rsm", "--samples"}) argv.emplace_back(a);
    argv.push_back(std::to_string(b.mpi_samples));
    argv.emplace_back("--out");
    argv.push_back(out.string());
    for (const std::string& a : b.run_arguments) argv.push_back(a);
    int rc = -1;
    try {
      rc = wait_process(spawn_process(argv, log, err, true));
    } catch (const std::system_error& e) {
      throw ComputeError(fmt::format("bench: cannot start mpirun: {}", e.code().message()));
    }
    const std::string text = fs::exists(log) ? field_data::read_text_file(log, "mpirun output") : std::string();
    std::smatch m;
    if (rc != 0 || !std::regex_search(text, m, std::regex("wall ([0-9.]+) s"))) {
      const std::string e = fs::exists(err) ? field_data::read_text_file(err, "mpirun errors") : std::string();
      throw ComputeError(fmt::format("bench: mpirun -n {} ... ntsu doe failed (exit {}): {}", ranks, rc, e.substr(0, 600)));
    }
    return std::stod(m[1].str());
  };
  const double r1 = sweep(1), r2 = sweep(2);
  return fmt::format("  mpi lhs ({} runs): 1 rank {:.3f} s, 2 ranks {:.3f} s (speed-up {:.2f}, efficiency {:.0f}%; "
                     "mpirun -n R --oversubscribe ntsu doe --jobs 1, the sweep's wall time)\n",
                     b.mpi_samples, r1, r2, r1 / r2, 50.0 * r1 / r2);
}
}  // namespace

std::string run_bench(const BenchOptions& b) {
  const RunBase in = resolve_run_base(b.run);
  const RunSettings& base = in.settings;
  if (b.long_duration_s != 0.0 &&
      !(std::isfinite(b.long_duration_s) && b.long_duration_s > base.settle_s && b.long_duration_s <= 3600.0))
    throw InputError(fmt::format("--long-duration: must be 0 (not timed) or in ({:g}, 3600] s, above --settle (got {:g})",
                                 base.settle_s, b.long_duration_s));
  auto time_runs = [&](const std::string& integrator, int repeats, RunResult* last, Keep keep = Keep::everything) {
    RunSettings st = base;
    st.integrator = integrator;
    double best = 1e300, total = 0.0;
    for (int i = 0; i < repeats; ++i) {
      const auto t0 = Clock::now();
      RunResult r = simulate(in.unit, in.soil, st, keep);
      const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
      best = std::min(best, dt);
      total += dt;
      if (last) *last = std::move(r);
    }
    return std::pair{best, total / repeats};
  };
  RunResult r;
  std::string studies_text;
  if (b.studies) {
    // Sweeps into fresh temporary directories (no reuse), wall time of run_doe as reported.
    namespace fs = std::filesystem;
    const fs::path tmp = fs::temp_directory_path() / fmt::format("ntsu-bench-{}", static_cast<long>(::getpid()));
    auto sweep = [&](const std::string& design, int jobs, int samples) {
      DoeOptions d;
      d.design = design;
      d.samples = samples;
      d.jobs = jobs;
      d.base = b.run;
      d.progress = false;
      d.handle_signals = false;
      d.out_dir = tmp / fmt::format("{}-{}-{}", design, jobs, samples);
      const DoeReport rep = run_doe(d);
      return rep.wall_time_s;
    };
    const double p1 = sweep("paper", 1, 0), p2 = sweep("paper", 2, 0);
    const double l1 = sweep("lhs", 1, b.lhs_samples), l2 = sweep("lhs", 2, b.lhs_samples);
    const std::string mpi_text = mpi_bench(b, tmp);
    // the Sobol study as `ntsu sensitivity --samples N --no-second-order --bootstrap 0` runs it
    SensitivityOptions so;
    so.base = b.run;
    so.sobol.samples = b.sobol_samples;
    so.sobol.second_order = false;
    so.sobol.bootstrap = 0;
    so.sobol.jobs = 0;
    so.out_dir = tmp / "sobol";
    const auto s0 = Clock::now();
    (void)run_sensitivity(so);
    const double sobol_s = std::chrono::duration<double>(Clock::now() - s0).count();
    // the run count the study itself reports (N (k + 2) for k factors, without second order)
    const std::size_t sobol_runs =
        nlohmann::json::parse(field_data::read_text_file(so.out_dir / "sensitivity.json", "sensitivity report"))
            .at("evaluations").get<std::size_t>();
    std::error_code ec;
    fs::remove_all(tmp, ec);
    studies_text = fmt::format(
        "  doe paper (19 runs): 1 job {:.3f} s, 2 jobs {:.3f} s (speed-up {:.2f}, efficiency {:.0f}%)\n"
        "  doe lhs ({} runs):   1 job {:.3f} s, 2 jobs {:.3f} s (speed-up {:.2f}, efficiency {:.0f}%)\n",
        p1, p2, p1 / p2, 50.0 * p1 / p2, b.lhs_samples, l1, l2, l1 / l2, 50.0 * l1 / l2) + mpi_text +
        fmt::format("  sobol (N = {}, first and total indices of 3 factors: {} runs on {} thread{}): {:.2f} s, {:.0f} "
                    "runs/s (issue 13's goal for N = 8192: under 60 s on 2 cores)\n",
                    b.sobol_samples, sobol_runs, resolve_jobs(0), resolve_jobs(0) == 1 ? "" : "s", sobol_s,
                    static_cast<double>(sobol_runs) / sobol_s);
  }
  // The end-to-end long run, as `ntsu simulate --duration T --out DIR` runs it: resolving the
  // cards, the run and its metrics, and writing timeseries.csv, events.csv and summary.json.
  std::string long_text;
  if (b.long_duration_s > 0.0) {
    namespace fs = std::filesystem;
    SimulateOptions lo = b.run;
    lo.settings.duration_s = b.long_duration_s;
    lo.write_files = true;
    lo.out_dir = fs::temp_directory_path() / fmt::format("ntsu-bench-long-{}", static_cast<long>(::getpid()));
    double best = 1e300, best_run = 0.0;
    std::uintmax_t bytes = 0;
    std::error_code ec;
    for (int i = 0; i < 3; ++i) {
      fs::remove_all(lo.out_dir, ec);
      const auto t0 = Clock::now();
      const SimulateReport rep = run_simulate(lo);
      const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
      if (dt < best) {
        best = dt;
        best_run = rep.wall_time_s;
      }
    }
    for (const char* f : {"timeseries.csv", "events.csv", "summary.json"}) bytes += fs::file_size(lo.out_dir / f, ec);
    fs::remove_all(lo.out_dir, ec);
    long_text = fmt::format(
        "  long run ({:g} s simulated, `ntsu simulate --duration {:g}` end to end, {:.1f} MB of files): best of 3 "
        "{:.3f} s -> {:.0f}x real time (issue 12's goal: >= 500x); the run {:.3f} s ({:.0f}x), the rest "
        "(cards, metrics, files) {:.3f} s\n",
        b.long_duration_s, b.long_duration_s, static_cast<double>(bytes) / 1e6, best, b.long_duration_s / best,
        best_run, b.long_duration_s / best_run, best - best_run);
  }
  const auto [cv_best, cv_mean] = time_runs("cvode", b.repeats, &r);
  const auto [gsl_best, gsl_mean] = time_runs("gsl", std::max(1, b.repeats / 4), nullptr);
  const auto [sweep_best, sweep_mean] = time_runs("cvode", b.repeats, nullptr, Keep::metrics);

  // Where the time goes: cost of one right-hand side evaluation on a state of the run.
  const model::UnitParams unit = apply_overrides(in.unit, base);
  const model::RowUnit m(unit, base.switches, base.velocity_m_per_s);
  const soil_surrogate::SurrogateSoil soil(in.soil, terrain_settings(base), m.soil_bodies,
                                           base.velocity_m_per_s);  // the timed run's soil
  const std::size_t mid = r.series.size() / 2;
  std::array<double, model::kStateSize> y{r.series.link_angle_rad[mid], r.series.arm_angle_rad[mid],
                                          r.series.press_arm_angle_rad[mid], 0.0, 0.0, 0.0};
  std::array<double, model::kStateSize> yd{};
  const model::ContactLatch latch;
  // Each kind of model evaluation timed on its own, on the same state: the right-hand side, the
  // event (root) functions and a sample's full observation.
  const int n_eval = 200000;
  volatile double sink = 0.0;  // keeps the timed loops from being optimized away
  auto per_call = [&](auto&& call) {
    const auto t0 = Clock::now();
    for (int i = 0; i < n_eval; ++i) sink = sink + call(1.0 + 1e-7 * i);
    return std::chrono::duration<double>(Clock::now() - t0).count() / n_eval;
  };
  const double rhs_cost = per_call([&](double t) {
    model::derivatives(m, soil, latch, t, y, yd);
    return yd[3];
  });
  std::array<double, model::kEventCount> g{};
  const double root_cost = per_call([&](double t) {
    model::event_functions(m, soil, t, y, g);
    return g[0];
  });
  const double sample_cost = per_call([&](double t) { return model::observe(m, soil, latch, t, y).frame_com_y_m; });
  const double t_rhs = rhs_cost * static_cast<double>(r.solver.rhs_evaluations);
  const double t_roots = root_cost * static_cast<double>(r.solver.root_evaluations);
  const double t_samples = sample_cost * static_cast<double>(r.series.size());
  const double t_rest = cv_best - t_rhs - t_roots - t_samples;
  const double rhs_total = t_rhs + t_roots + t_samples;
  auto pct = [&](double x) { return 100.0 * x / cv_best; };
  const std::string breakdown = fmt::format(
      "  where the best run's time goes (each evaluation timed alone on a state of the run): right-hand sides "
      "{:.2f} ms ({:.0f}%, {:.3f} us each), root functions {:.2f} ms ({:.0f}%, {:.3f} us), samples' observations "
      "{:.2f} ms ({:.0f}%, {:.3f} us), CVODE and the rest (its linear algebra, interpolation, the time series, "
      "metrics) {:.2f} ms ({:.0f}%)\n",
      1e3 * t_rhs, pct(t_rhs), 1e6 * rhs_cost, 1e3 * t_roots, pct(t_roots), 1e6 * root_cost, 1e3 * t_samples,
      pct(t_samples), 1e6 * sample_cost, 1e3 * t_rest, pct(t_rest));
  const double sim = base.duration_s;
  return fmt::format(
      "ntsu {} bench: {:.3g} s run at {:.3g} m/s, CI {:.3g} MPa, {} repeats\n"
      "  cvode: best {:.3f} ms, mean {:.3f} ms per run -> {:.0f}x real time (best), {:.0f}x (mean)\n"
      "  cvode, a sweep's run (Keep::metrics: the samples before --settle not observed; the same metrics): best "
      "{:.3f} ms, mean {:.3f} ms -> {:.0f}x real time (best)\n"
      "  gsl  : best {:.3f} ms, mean {:.3f} ms per run -> {:.0f}x real time; cvode/gsl speed ratio {:.2f}\n"
      "  cvode run: {} steps, {} rhs evaluations (incl. finite-difference Jacobians: {}), {} root "
      "evaluations, {} samples, {} events\n"
      "  one model evaluation (rhs) {:.3f} us -> about {:.0f}% of the best run in model evaluations "
      "(rhs + roots + samples), the rest in CVODE and output{}\n",
      ntsu_version(), sim, base.velocity_m_per_s, in.soil.cone_index.mean_0_100mm() / 1e6,
      b.repeats, 1e3 * cv_best, 1e3 * cv_mean, sim / cv_best, sim / cv_mean, 1e3 * sweep_best, 1e3 * sweep_mean,
      sim / sweep_best, 1e3 * gsl_best,
      1e3 * gsl_mean, sim / gsl_best, gsl_best / cv_best, r.solver.steps, r.solver.rhs_evaluations,
      r.solver.jacobian_evaluations, r.solver.root_evaluations, r.series.size(), r.events.size(),
      1e6 * rhs_cost, 100.0 * rhs_total / cv_best, "") + breakdown + long_text + studies_text;
}

std::string run_dem_mode_bench(const BenchOptions& b, const std::optional<std::filesystem::path>& json) {
  SimulateOptions o = b.run;
  o.settings.soil_model = "dem";
  o.dem_mode_allowed = true;
  o.write_files = false;
  o.dem.progress = false;
  const RunBase in = resolve_run_base(o);
  const auto seconds = [](Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); };

  // 1. the DEM-mode run
  auto t0 = Clock::now();
  const DemRunReport dem = run_dem(in, o.dem, {}, false);
  const double dem_wall = seconds(t0);
  const double pss = dem.dem["performance"]["particle_steps_per_s"].get<double>();
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const double peak_MiB = static_cast<double>(usage.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
  // 2. the bare engine on the particles that run started with, same threads
  const double bare = bare_engine_particle_steps_per_s(in, o.dem, 400);
  // 3. the surrogate run of the same settings (best of a few)
  RunBase sur = in;
  sur.settings.soil_model = "surrogate";
  double sur_wall = 1e300;
  for (int k = 0; k < 5; ++k) {
    t0 = Clock::now();
    (void)simulate(sur.unit, sur.soil, sur.settings);
    sur_wall = std::min(sur_wall, seconds(t0));
  }
  const std::uint64_t particles = dem.dem["particles_max"].get<std::uint64_t>();
  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "bench --dem-mode";
  j["inputs"] = dem.inputs;
  j["dem_mode"] = {{"wall_time_s", dem_wall},
                   {"simulated_s", in.settings.duration_s},
                   {"particles_max", particles},
                   {"particles_moving_max", dem.dem["particles_moving_max"]},
                   {"moving_particle_steps_per_s", dem.dem["performance"]["moving_particle_steps_per_s"]},
                   {"dem_steps", dem.dem["dem_steps"]},
                   {"particle_steps_per_s", pss},
                   {"peak_memory_MiB", peak_MiB},
                   {"moving_patch", dem.dem["moving_patch"]},
                   {"patch_length_m", dem.dem["patch_length_m"]},
                   {"threads", dem.dem["threads"]}};
  j["bare_engine"] = {{"particle_steps_per_s", bare}, {"steps", 400}};
  j["surrogate"] = {{"wall_time_s", sur_wall}};
  j["ratios"] = {{"dem_mode_over_bare_engine_particle_steps", bare > 0.0 ? pss / bare : 0.0},
                 {"dem_mode_over_surrogate_time", sur_wall > 0.0 ? dem_wall / sur_wall : 0.0}};
  if (json) {
    const std::filesystem::path dir = json->parent_path().empty() ? std::filesystem::path(".") : json->parent_path();
    check_output_directory(dir);
    write_files_atomically(dir, {{json->filename().string(), j.dump(2) + "\n"}});
  }
  return fmt::format(
      "ntsu bench --dem-mode: {} s at {:.3g} m/s on {} ({} patch), {} threads\n"
      "  DEM mode       {:10.1f} s wall, up to {} particles ({} moving), {:.3e} particle-steps/s ({:.3e} of moving "
      "ones), peak memory {:.0f} MiB\n"
      "  bare engine    {:.3e} particle-steps/s on the same particles (ratio {:.2f})\n"
      "  surrogate      {:10.4f} s wall (best of 5); DEM mode / surrogate = {:.3g}\n",
      in.settings.duration_s, in.settings.velocity_m_per_s, o.dem.bed_file ? o.dem.bed_file->string() : "?",
      dem.dem["moving_patch"].get<bool>() ? fmt::format("{:.2f} m", dem.dem["patch_length_m"].get<double>()) : "whole-bed",
      dem.dem["threads"].get<int>(), dem_wall, particles, dem.dem["particles_moving_max"].get<std::uint64_t>(), pss,
      dem.dem["performance"]["moving_particle_steps_per_s"].get<double>(), peak_MiB, bare, bare > 0.0 ? pss / bare : 0.0, sur_wall,
      sur_wall > 0.0 ? dem_wall / sur_wall : 0.0);
}

}  // namespace ntsu::studies
