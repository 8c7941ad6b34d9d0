#pragma once
/// ntsu bench: the surrogate run against real time and against the GSL cross-check integrator, and
/// (--studies) the paper design and an LHS sweep on 1 and 2 jobs, and the MPI sweep on 1 and 2 ranks. The DEM kernel bench is in
/// dem_studies/cone.hpp (run_dem_bench).

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "ntsu/run/commands.hpp"

namespace ntsu::studies {

struct BenchOptions {
  SimulateOptions run{};
  int repeats = 20;
  bool studies = false;  ///< also time the paper design (1 and 2 jobs) and a 500-run LHS
  int lhs_samples = 500;
  /// --studies with MPI built: the MPI sweep of an LHS of this many runs on 1 and 2 ranks, each
  /// `mpirun -n R --oversubscribe ntsu_executable doe --jobs 1 ...` as a child process.
  int mpi_samples = 2000;
  /// --studies: a Sobol study (first-order and total indices) of the study's three factors at
  /// N = sobol_samples, N (3 + 2) runs, on every core (issue 13: 2^13, 40,960 runs, in < 1 min).
  std::size_t sobol_samples = 8192;
  /// The end-to-end long run: `ntsu simulate --duration long_duration_s` as the command runs it
  /// (resolving, the run, metrics and its three files), best of 3; 0: not timed. Must exceed
  /// the run's settle time.
  double long_duration_s = 100.0;
  std::filesystem::path ntsu_executable;   ///< the ntsu to launch under mpirun (empty: not timed)
  std::vector<std::string> run_arguments;  ///< the run options as given, passed on to those doe runs
};

/// Times the run (default: the centre point) and reports simulated seconds per wall second,
/// against real time and against the GSL cross-check integrator on the same run.
[[nodiscard]] std::string run_bench(const BenchOptions& options);

/// The full DEM mode against the surrogate (ntsu bench --dem-mode): one DEM-mode run of
/// options.run (default the centre point; options.run.dem names the bed and the DEM settings),
/// the bare engine on the same particles and thread count, and the surrogate run of the same
/// settings, all in this one call. Reports wall time, particles, particle-steps per second and
/// their ratio to the bare engine's, peak memory, and the DEM / surrogate time ratio. `json`:
/// also write the figures there.
[[nodiscard]] std::string run_dem_mode_bench(const BenchOptions& options, const std::optional<std::filesystem::path>& json);

}  // namespace ntsu::studies
