#pragma once
/// ntsu bench: the surrogate run against real time and against the GSL cross-check integrator, and
/// (--studies) the paper design and an LHS sweep on 1 and 2 jobs. The DEM kernel bench is in
/// dem_studies/cone.hpp (run_dem_bench).

#include <string>

#include "ntsu/run/commands.hpp"

namespace ntsu::studies {

struct BenchOptions {
  SimulateOptions run{};
  int repeats = 20;
  bool studies = false;  ///< also time the paper design (1 and 2 jobs) and a 500-run LHS
  int lhs_samples = 500;
};

/// Times the run (default: the centre point) and reports simulated seconds per wall second,
/// against real time and against the GSL cross-check integrator on the same run.
[[nodiscard]] std::string run_bench(const BenchOptions& options);

}  // namespace ntsu::studies
