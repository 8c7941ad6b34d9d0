#include "ntsu/bench/bench.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>

#include "ntsu/doe/sweep.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/soil_surrogate/surrogate_soil.hpp"

namespace ntsu::studies {
namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

std::string run_bench(const BenchOptions& b) {
  const RunBase in = resolve_run_base(b.run);
  const RunSettings& base = in.settings;
  auto time_runs = [&](const std::string& integrator, int repeats, RunResult* last) {
    RunSettings st = base;
    st.integrator = integrator;
    double best = 1e300, total = 0.0;
    for (int i = 0; i < repeats; ++i) {
      const auto t0 = Clock::now();
      RunResult r = simulate(in.unit, in.soil, st);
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
    std::error_code ec;
    fs::remove_all(tmp, ec);
    studies_text = fmt::format(
        "  doe paper (19 runs): 1 job {:.3f} s, 2 jobs {:.3f} s (speed-up {:.2f}, efficiency {:.0f}%)\n"
        "  doe lhs ({} runs):   1 job {:.3f} s, 2 jobs {:.3f} s (speed-up {:.2f}, efficiency {:.0f}%)\n",
        p1, p2, p1 / p2, 50.0 * p1 / p2, b.lhs_samples, l1, l2, l1 / l2, 50.0 * l1 / l2);
  }
  const auto [cv_best, cv_mean] = time_runs("cvode", b.repeats, &r);
  const auto [gsl_best, gsl_mean] = time_runs("gsl", std::max(1, b.repeats / 4), nullptr);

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
  const int n_rhs = 200000;
  const auto t0 = Clock::now();
  volatile double sink = 0.0;  // keeps the timed loop from being optimized away
  for (int i = 0; i < n_rhs; ++i) {
    model::derivatives(m, soil, latch, 1.0 + 1e-7 * i, y, yd);
    sink = sink + yd[3];
  }
  const double rhs_cost = std::chrono::duration<double>(Clock::now() - t0).count() / n_rhs;
  const double rhs_total = rhs_cost * static_cast<double>(r.solver.rhs_evaluations + r.series.size() +
                                                          r.solver.root_evaluations);
  const double sim = base.duration_s;
  return fmt::format(
      "ntsu {} bench: {:.3g} s run at {:.3g} m/s, CI {:.3g} MPa, {} repeats\n"
      "  cvode: best {:.3f} ms, mean {:.3f} ms per run -> {:.0f}x real time (best), {:.0f}x (mean)\n"
      "  gsl  : best {:.3f} ms, mean {:.3f} ms per run -> {:.0f}x real time; cvode/gsl speed ratio {:.2f}\n"
      "  cvode run: {} steps, {} rhs evaluations (incl. finite-difference Jacobians: {}), {} root "
      "evaluations, {} samples, {} events\n"
      "  one model evaluation (rhs) {:.3f} us -> about {:.0f}% of the best run in model evaluations "
      "(rhs + roots + samples), the rest in CVODE and output{}\n",
      ntsu_version(), sim, base.velocity_m_per_s, in.soil.cone_index.mean_0_100mm() / 1e6,
      b.repeats, 1e3 * cv_best, 1e3 * cv_mean, sim / cv_best, sim / cv_mean, 1e3 * gsl_best,
      1e3 * gsl_mean, sim / gsl_best, gsl_best / cv_best, r.solver.steps, r.solver.rhs_evaluations,
      r.solver.jacobian_evaluations, r.solver.root_evaluations, r.series.size(), r.events.size(),
      1e6 * rhs_cost, 100.0 * rhs_total / cv_best, "") + studies_text;
}

}  // namespace ntsu::studies
