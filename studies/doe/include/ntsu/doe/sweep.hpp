#pragma once
/// The parallel sweep of a design and the `ntsu doe` command as a library call.
///
/// Every run is the base unit card, soil card and RunSettings with its row's factor values applied
/// (design.hpp lists the keys), run by simulate() on a pool of threads that share only the
/// read-only base inputs: the table is the same whatever the job count. Each finished run is
/// written atomically to DIR/runs/run_<test>.json with its complete inputs (every card value,
/// every setting, the seed and the ntsu version); rerunning into the same DIR reuses a run whose
/// file holds identical inputs and status ok, so an interrupted sweep resumes and loses nothing.
/// Seeds: every run uses the base seed (common random numbers: all runs cross the same roughness
/// and heterogeneity field, so replicated points give identical results) unless seed is a factor
/// or seed_per_run is set (run seed = base seed + test - 1).
/// Replicates (replicates = R > 1, surrogate only): each design row runs on R seeds, replicate
/// k = 1..R on the row's seed + k - 1, where the row's seed is the rule above except that with
/// seed_per_run it is base seed + (test - 1) R (so no two runs of the sweep share a seed; R = 1 is
/// the rule above). Without seed_per_run every row crosses the same R fields (common random
/// numbers again). Each replicate is its own run and record: replicate 1 in runs/run_<test>.json
/// (so a sweep rerun with more replicates reuses it), replicate k >= 2 in runs/run_<test>_rep<k>.json.
///
/// Outputs (written atomically, beside their final names, then renamed):
///   DIR/results.csv   '#' lines (version, design, seeding, inputs, factors, notes), then the header
///                     test, <factor names>, seeding_intensity_mm, vertical_force_N, max_amplitude_mm,
///                     <the other metrics of metrics_json in its order>, seed, status, error, source
///                     one row per run in design order; status ok | failed | not run (interrupted);
///                     a failed run has empty metric cells and its error message.
///                     With replicates: one row per design row; the metric cells are the means
///                     over the replicates that finished ok, seed is replicate 1's, and the
///                     header ends in replicates (the ok count), then per metric <metric>_sd,
///                     <metric>_ci95_low, <metric>_ci95_high (replicate_statistics; empty with
///                     one ok replicate); status ok (all ok) | partial (some failed: the error
///                     names them, the statistics are over the ok ones) | failed (none ok) |
///                     not run (a replicate not run: no statistics until the sweep is resumed).
///   DIR/results.json  ntsu_version, command, design, inputs, seeding, factors, notes, summary, rows;
///                     with replicates each row adds replicates, seeds, statistics (per metric
///                     mean, std, ci95, min, max) and replicate_runs (replicate, seed, status,
///                     error), and the summary the replicate counts.
/// Neither holds wall times or the job count, so the same inputs give byte-identical files.
///
/// Under mpirun (mpi.hpp) every rank validates its inputs and the ranks compare them in a start
/// handshake; rank 0 decides which runs are done, hands out the others to the ranks one at a
/// time, writes every record and both tables. results.csv is the same for any rank count; the
/// records and results.json record "rank" (the rank that computed the run, kept when it is reused;
/// null for a not-run row) and results.json "ranks" (the rank count): those keys alone differ.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ntsu/run/commands.hpp"
#include "ntsu/doe/design.hpp"
#include "ntsu/run/outputs.hpp"

namespace ntsu::studies {

struct DoeOptions {
  /// paper | box-behnken | full-factorial | lhs, or the path of a CSV of runs (ends in .csv).
  std::string design = "paper";
  /// Factors (TOML); default: the study's Table 5 (velocity, SSC, cone index at 3 levels).
  std::optional<std::filesystem::path> factors_file;
  int samples = 20;        ///< lhs: number of runs, >= 1
  int centre_points = 3;   ///< box-behnken: centre runs after the edges, >= 0
  std::optional<std::uint64_t> design_seed;  ///< lhs sampling seed; default base.settings.seed
  /// A design already made (its factors and rows), run instead of design / factors_file /
  /// samples / centre_points: validate --against dem runs each bed's share of a design this way.
  std::optional<Design> given_design;
  int jobs = 0;            ///< threads; 0: the cores this process may run on (resolve_jobs)
  bool seed_per_run = false;  ///< run seed = base seed + test - 1 (replicates then differ)
  int replicates = 1;  ///< seeds per design row, in [1, 100000]; > 1 only with the surrogate
  /// Cards and run settings every run starts from (unit_card, soil_card or cone_index_MPa,
  /// velocity_kmh, settings); its out_dir and write_files are not used.
  SimulateOptions base{};
  std::filesystem::path out_dir = "ntsu-doe";
  bool progress = true;        ///< progress bar on stderr, only when stderr is a terminal
  bool handle_signals = true;  ///< SIGINT/SIGTERM stop dispatching (handlers restored after)
  /// Test hook: stop dispatching once this many runs have been computed (reused ones not
  /// counted), as an interruption would.
  std::optional<std::size_t> stop_after_runs;
  /// Another stop request (e.g. from a caller's own signal handling); polled between runs.
  const std::atomic<bool>* stop = nullptr;
  /// Test hook: called with each run's settings just before it is simulated; what it throws
  /// fails that run (as a solver failure would).
  std::function<void(const RunSettings&)> before_run;
};

struct DoeRow {
  int test = 0;
  std::vector<Level> values;  ///< factor values, in the design's factor order
  std::string source;         ///< from the design
  std::string note;
  std::uint64_t seed = 0;
  std::string status;         ///< "ok", "failed" or "not run"; with replicates also "partial"
  std::string error;          ///< failed: the message
  Json metrics;               ///< metrics_json of the run (null unless ok); replicates: the means
  bool reused = false;        ///< taken from DIR/runs (not recomputed); replicates: all were
  std::optional<int> rank;    ///< the MPI rank that computed it (its record's; 0 without mpirun); none: not run
                              ///< (replicates: replicate 1's)
  // With replicates (DoeReport::replicates > 1):
  std::size_t replicates_ok = 0;      ///< replicates that finished ok
  std::vector<std::uint64_t> seeds;   ///< of replicate 1..R
  Json statistics;                    ///< replicate_statistics(...)["metrics"] of the ok ones (or null)
  Json replicate_runs = Json::array();  ///< per replicate: replicate, seed, status, error, rank
};

struct DoeReport {
  Design design;
  std::vector<DoeRow> rows;  ///< design order
  std::size_t computed = 0;  ///< runs simulated now (ok or failed)
  std::size_t reused = 0;    ///< runs taken from DIR/runs
  std::size_t failed = 0;    ///< rows failed (with replicates: rows where none finished ok)
  std::size_t partial = 0;   ///< replicates: rows where some (not all) replicates failed
  std::size_t not_run = 0;   ///< rows left when interrupted
  int replicates = 1;        ///< seeds per design row
  bool interrupted = false;  ///< stopped by a signal, `stop` or stop_after_runs: rerun to resume
  int jobs = 0;              ///< threads used (on each rank)
  int rank = 0;              ///< this process's MPI rank; only rank 0 has rows, tables and a summary
  int ranks = 1;             ///< the rank count of the mpirun job (1 without mpirun)
  double wall_time_s = 0.0;  ///< the sweep's, from after MPI's start-up (MPI_Init) under mpirun
  std::filesystem::path results_csv, results_json;
  std::string summary_text;  ///< short human summary (runs, reused, failed, wall time, files)
};

/// Loads and validates everything (factors, design, base cards and settings, the output
/// directory) before running anything, then sweeps and writes DIR/runs/, DIR/results.csv and
/// DIR/results.json. A run that fails is recorded in its row; the others finish.
/// Throws DesignError / std::invalid_argument / field_data::CardError for bad input (nothing is
/// written), OutputError when DIR is not writable.
[[nodiscard]] DoeReport run_doe(const DoeOptions& options);

/// One run's inputs, with its factor values applied.
struct RunInputs {
  model::UnitParams unit;
  soil_surrogate::SoilCard soil;
  RunSettings settings;
};

/// The base's cards and `settings` with the factors' values applied (one value per factor, in
/// order): the one way a design point becomes a run (sweeps, sensitivity studies). Throws
/// InputError for a cone index out of range.
[[nodiscard]] RunInputs apply_factors(const RunBase& base, const RunSettings& settings,
                                      const std::vector<Factor>& factors, const std::vector<Level>& values);

/// The resume check of a sweep: the metrics of a run record (the text of DIR/runs/run_<test>.json)
/// when a run of these inputs may reuse it (status ok, identical inputs, every metric a number);
/// nullopt otherwise: an unreadable, torn or edited record is rerun and replaced.
[[nodiscard]] std::optional<Json> reusable_run_metrics(std::string_view record_text, const Json& inputs);

/// The results.csv header for a design (test, factors, metrics, seed, status, error, source; with
/// replicates > 1 then replicates and <metric>_sd, _ci95_low, _ci95_high per metric).
[[nodiscard]] std::vector<std::string> results_columns(const Design& design, int replicates = 1);

}  // namespace ntsu::studies
