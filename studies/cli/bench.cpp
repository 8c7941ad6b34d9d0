// ntsu bench: its options and what it runs.
#include <fmt/format.h>

#include <iostream>

#include "commands.hpp"
#include "ntsu/bench/bench.hpp"
#include "ntsu/dem_studies/cone.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_bench(CLI::App& app) {
  static studies::BenchOptions bench;
  auto* bench_cmd = app.add_subcommand(
      "bench", "Times the run (default: the centre point): simulated seconds per wall second");
  add_run_options(*bench_cmd, bench.run);
  bench_cmd->add_option("--repeats", bench.repeats, "Timed runs")->capture_default_str()
      ->check(CLI::Range(1, 100000));
  bench_cmd->add_flag("--studies", bench.studies,
                      "Also time the paper design with 1 and 2 jobs and an LHS sweep (--lhs-samples)");
  bench_cmd->add_option("--lhs-samples", bench.lhs_samples, "Runs of the LHS sweep")->capture_default_str()
      ->check(CLI::Range(2, 100000));
  bench_cmd->add_option("--mpi-samples", bench.mpi_samples,
                        "Runs of the MPI sweep of --studies (mpirun -n 1 and -n 2 as child processes; MPI builds)")
      ->capture_default_str()->check(CLI::Range(2, 1000000));
  bench_cmd->add_option("--sobol-samples", bench.sobol_samples,
                        "N of the Sobol study of --studies (a power of 2 >= 16: N (3 + 2) runs)")
      ->capture_default_str();

  bench_cmd->add_option("--long-duration", bench.long_duration_s,
                        "Simulated time (s) of the end-to-end long run (ntsu simulate with its files, best of 3), "
                        "0: not timed; otherwise above --settle, at most 3600")
      ->capture_default_str()->type_name("S");

  static studies::DemBenchOptions dem_bench;
  static bool bench_dem = false;
  bench_cmd->add_flag("--dem", bench_dem,
                      "Time the mini-DEM engine instead (unbonded study bed): settling and penetration, "
                      "particle-steps per second per thread count");
  bench_cmd->add_option("--particles", dem_bench.particles, "DEM: particles in the 300 x 300 x 600 mm bin")
      ->capture_default_str()->check(CLI::Range(100, 10000000));
  bench_cmd->add_option("--settle-steps", dem_bench.settle_steps, "DEM: timed settling steps")->capture_default_str();
  bench_cmd->add_option("--pen-steps", dem_bench.penetration_steps, "DEM: timed penetration steps")->capture_default_str();
  bench_cmd->add_option("--threads", dem_bench.threads, "DEM: thread counts, comma-separated")->delimiter(',');
  bench_cmd->add_option("--json", dem_bench.json, "DEM: also write the figures to this JSON file")->type_name("FILE");
  static bool bench_dem_mode = false;
  bench_cmd->add_flag("--dem-mode", bench_dem_mode,
                      "Time the full DEM mode (--bed FILE) against the bare engine on the same particles and the "
                      "surrogate run of the same settings; --duration 0.05 --settle 0.02 for a quick check");
  bench_cmd->add_option("--bed", bench.run.dem.bed_file, "DEM mode: the bed file")->type_name("FILE");
  bench_cmd->add_option("--patch-length", bench.run.dem.patch_length_m, "DEM mode: patch length (m), 0: the whole bed")
      ->type_name("M");
  bench_cmd->add_option("--patch-width", bench.run.dem.patch_width_m, "DEM mode: width of the patch's moving core (m)")
      ->type_name("M");
  bench_cmd->add_option("--patch-depth", bench.run.dem.patch_depth_m,
                        "DEM mode: depth of the patch's moving core below the surface (m)")
      ->type_name("M");
  bench_cmd->add_option("--dem-step", bench.run.dem.dem_step_s, "DEM mode: DEM step (s)")->capture_default_str();
  bench_cmd->add_option("--coupling-interval", bench.run.dem.coupling_interval_s, "DEM mode: coupling interval (s)")
      ->capture_default_str();
  return {bench_cmd, [=]() -> int {
    record_given(*bench_cmd, bench.run);
    if (bench_cmd->count("--long-duration") > 0 && (bench_dem || bench_dem_mode))
      throw ntsu::InputError("--long-duration: times the surrogate's long run; not with --dem or --dem-mode");
    if (bench_dem_mode) {
      if (bench_dem) throw ntsu::InputError("--dem-mode: give either --dem (the engine) or --dem-mode (the DEM mode)");
      if (dem_bench.threads.size() > 1)
        throw ntsu::InputError("--threads: --dem-mode times one thread count (got several)");
      bench.run.dem.threads = dem_bench.threads.empty() || bench_cmd->count("--threads") == 0 ? 0 : dem_bench.threads[0];
      std::cout << studies::run_dem_mode_bench(bench, dem_bench.json);
      return 0;
    }
    for (const char* dem_opt : {"--bed", "--patch-length", "--patch-width", "--patch-depth", "--dem-step", "--coupling-interval"})
      if (bench_cmd->count(dem_opt) > 0)
        throw ntsu::InputError(std::string(dem_opt) + ": a DEM-mode option; add --dem-mode");
    if (bench_dem) {
      std::cout << studies::run_dem_bench(dem_bench);
      return 0;
    }
    for (const char* dem_opt : {"--particles", "--settle-steps", "--pen-steps", "--threads", "--json"})
      if (bench_cmd->count(dem_opt) > 0)
        throw ntsu::InputError(std::string(dem_opt) + ": a DEM option; add --dem (ntsu bench --dem " + dem_opt + " ...)");
    bench.run.write_files = false;
    for (const char* studies_opt : {"--lhs-samples", "--mpi-samples", "--sobol-samples"})
      if (!bench.studies && bench_cmd->count(studies_opt) > 0)
        throw ntsu::InputError(std::string(studies_opt) + ": times a study; add --studies");
    if (bench.sobol_samples < 16 || (bench.sobol_samples & (bench.sobol_samples - 1)) != 0)
      throw ntsu::InputError(fmt::format("--sobol-samples: must be a power of 2, at least 16 (got {})", bench.sobol_samples));
    if (bench.studies) {
      // the MPI sweep launches this ntsu under mpirun with the run options given here
      std::error_code ec;
      bench.ntsu_executable = std::filesystem::read_symlink("/proc/self/exe", ec);
      for (const std::string& name : bench.run.given) {
        if (name == "--repeats" || name == "--studies" || name == "--lhs-samples" || name == "--mpi-samples" ||
            name == "--sobol-samples" || name == "--long-duration")
          continue;
        const CLI::Option* opt = bench_cmd->get_option(name);
        bench.run_arguments.push_back(name);
        if (opt->get_type_size() != 0)
          for (const std::string& v : opt->results()) bench.run_arguments.push_back(v);
      }
    }
    std::cout << studies::run_bench(bench);
    return 0;
  }};
}

}  // namespace ntsu::cli
