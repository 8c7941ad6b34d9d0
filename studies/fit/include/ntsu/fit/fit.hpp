#pragma once
/// Calibration of surrogate coefficients against reference runs, comparison of a results table
/// with a reference table, and optimization of the working settings (issue 3).
///
/// fit: nonlinear least squares (GSL gsl_multifit_nlinear, trust region, finite-difference
/// Jacobian) of chosen card parameters p so that the simulated seeding intensity and vertical
/// force match the reference runs:
///   min_p sum_i ((Y1_sim,i(p) - Y1_ref,i) / s1)^2 + ((Y2_sim,i(p) - Y2_ref,i) / s2)^2
/// with s1, s2 the pure-error standard deviations of the reference's replicated runs (the
/// measurement scale of each response). Confidence intervals: cov = s^2 (J^T J)^-1,
/// s^2 = SSR / (n - p), p +- t(0.975, n - p) sqrt(cov_jj).

#include <array>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ntsu/field_data/table.hpp"
#include "ntsu/run/commands.hpp"
#include "ntsu/run/outputs.hpp"

namespace ntsu::studies {

using field_data::Table;

/// One run of a reference table (the study's Table 6 layout).
struct ReferenceRun {
  int test = 0;
  double velocity_m_per_s = 0.0;
  double ssc_N_per_mm = 0.0;
  double cone_index_MPa = 0.0;
  double seeding_intensity_mm = 0.0;
  double vertical_force_N = 0.0;
  double max_amplitude_mm = 0.0;
};

/// Reads test, working_velocity_m_per_s, spring_stiffness_N_per_mm, cone_index_MPa and the three
/// responses (max_amplitude_mm optional). Throws TableError naming the file, column and line.
[[nodiscard]] std::vector<ReferenceRun> read_reference_runs(const std::filesystem::path& file);

/// Pure-error standard deviation of a response over groups of identical factor settings
/// (NaN when there are no replicates).
[[nodiscard]] double replicate_sd(const std::vector<ReferenceRun>& runs,
                                  double ReferenceRun::*response);

struct FitOptions {
  std::filesystem::path reference;  ///< e.g. field_data/reference/doe_results_calibration.csv
  /// Card keys to fit: soil-card keys apply to all three built-in soils (or --soil), unit-card
  /// keys to the unit.
  /// The default four: the opener law's two coefficients, the frame mass (the study gives no
  /// masses) and the downforce spring's free length (nor its geometry; MODEL.md section 9).
  std::vector<std::string> parameters{"opener.bearing_coefficient", "opener.speed_coefficient_s2_per_m2",
                                      "frame.mass_kg", "spring.free_length_m"};
  SimulateOptions base{};       ///< unit, soil and run settings of every run
  std::filesystem::path out_dir = "ntsu-fit";
  int jobs = 0;                 ///< threads for the runs of one evaluation (0: all cores)
  int max_iterations = 40;
  /// Cross-validation schemes reported next to the fit: 0 = leave-one-out, k >= 2 = k-fold
  /// (run i in fold i mod k, in table order). Empty: none.
  std::vector<int> cross_validation{0, 4};
  /// Responses in the objective, each scaled by the pure-error sd of the reference's replicated
  /// runs: any of seeding_intensity_mm, vertical_force_N, max_amplitude_mm.
  std::vector<std::string> responses{"seeding_intensity_mm", "vertical_force_N"};
  /// Seeds per run (1-1000): each run's simulated responses, in the fit and in the held-out
  /// predictions, are the means over the seeds seed .. seed + replicates - 1, the same for every
  /// run (common random numbers, as `ntsu doe --replicates`). One seed is one draw of the random
  /// fields; the mean is the run's expected response, which a noisy one (the amplitude) needs.
  int replicates = 1;
  /// A progress bar on stderr while the fit and its cross-validation run (a terminal only).
  bool progress = true;
  /// Called after each residual evaluation of any fit (the progress bar's hook); may be empty.
  std::function<void()> on_evaluation;
};

/// Prediction error of one response on runs left out of the fit.
struct PredictionError {
  std::string response;
  std::size_t n = 0;  ///< held-out runs with a reference value
  double mae = 0.0;
  double rmse = 0.0;
  double bias = 0.0;  ///< mean of predicted - reference
};

struct CrossValidation {
  std::string scheme;  ///< "leave-one-out" or "4-fold"
  int folds = 0;
  std::vector<PredictionError> errors;  ///< seeding_intensity_mm, vertical_force_N, max_amplitude_mm
  /// Per run: the predictions of the fit that left it out (reference order).
  std::vector<std::array<double, 3>> predictions;
  std::size_t failed_fits = 0;  ///< folds whose fit or prediction failed (their runs are not counted)
};

/// Refits on every fold's training runs and predicts its held-out runs. folds = runs.size() is
/// leave-one-out. Throws InputError when a fold would leave no more residuals than parameters.
[[nodiscard]] CrossValidation cross_validate(const std::vector<ReferenceRun>& runs, const FitOptions& o, int folds);

struct FittedParameter {
  std::string key;
  double initial = 0.0;
  double value = 0.0;
  double std_error = 0.0;
  double ci95_low = 0.0;
  double ci95_high = 0.0;
  /// false when no run responds to the parameter at the fitted point (its Jacobian column is
  /// zero): its value is then one of many that fit as well, and std_error and the interval are NaN
  bool identified = true;
};

struct FitResidual {
  ReferenceRun reference;
  double seeding_intensity_mm = 0.0;  ///< simulated with the fitted parameters
  double vertical_force_N = 0.0;
  double max_amplitude_mm = 0.0;
};

struct FitResult {
  std::vector<FittedParameter> parameters;
  std::vector<FitResidual> runs;
  std::vector<std::string> responses;  ///< fitted, in the residuals' order
  std::vector<double> scales;          ///< each response's scale (its unit)
  double chi2_initial = 0.0;
  double chi2 = 0.0;
  int iterations = 0;
  long evaluations = 0;            ///< residual evaluations (each = replicates runs per reference row)
  std::string stop_reason;
};

/// The fit itself (no files). Throws std::invalid_argument for unknown keys.
[[nodiscard]] FitResult fit_reference(const std::vector<ReferenceRun>& runs, const FitOptions& o);

/// ntsu fit: fits, writes DIR/fit.txt, DIR/fit.json and the calibrated cards; returns the report.
[[nodiscard]] std::string run_fit(const FitOptions& options);

struct CompareOptions {
  std::filesystem::path reference;
  std::filesystem::path results;  ///< a results.csv of ntsu doe (or any table with the columns)
  std::filesystem::path out_dir;  ///< empty: print only
};
/// ntsu compare: per-run and per-response differences, MAE, bias, correlation, main-effect signs.
[[nodiscard]] std::string run_compare(const CompareOptions& options);

/// What the two sides of a comparison are called, and how many runs must match.
struct ComparisonSides {
  std::string reference = "reference";
  std::string results = "simulated";
  std::size_t min_matched = 2;
};

struct EffectSign {
  std::string factor;       ///< velocity, ssc or cone_index
  double reference = 0.0;   ///< mean at the factor's high level minus mean at its low level
  double results = 0.0;
  bool sign_agrees = false;
};

/// One response over the runs that both tables give a value for (joined by test).
struct ResponseComparison {
  std::string name;
  std::size_t n = 0;
  double mae = 0.0, bias = 0.0, max_abs_difference = 0.0;
  double correlation = 0.0;  ///< NaN when either side is constant
  std::vector<EffectSign> main_effects;  ///< the factors with two levels or more among the runs
  std::vector<int> tests;
  std::vector<double> reference, results;
  std::vector<std::array<double, 3>> factor_values;  ///< velocity, SSC, cone index of each run
};

struct TableComparison {
  std::vector<ResponseComparison> responses;  ///< every metric both tables have, metrics_json's order
  std::string text;  ///< statistics, main effects and the per-run table of the study's responses
  Json json;         ///< the same, every compared response per run
};

/// The one comparison of two tables of runs, joined by test: the reference's factor columns are
/// working_velocity_m_per_s, spring_stiffness_N_per_mm and cone_index_MPa; a response is every
/// metric column present in both (an empty cell, such as a failed run's, is left out). Throws
/// InputError (TableError) for a missing column or a bad cell, naming the file, line and column,
/// or when fewer than sides.min_matched tests match.
[[nodiscard]] TableComparison compare_tables(const Table& reference, const Table& results,
                                             const ComparisonSides& sides = {});

struct DemValidationOptions {
  /// The DEM mode's runs, read (--results): a CSV with test, working_velocity_m_per_s,
  /// spring_stiffness_N_per_mm, cone_index_MPa (the level the bed's soil set stands for) and metric
  /// columns (the names of summary.json); optional status (rows not "ok" are left out), duration_s
  /// and settle_s (which must equal the surrogate's). Exclusive with `design`.
  std::filesystem::path results;
  /// The DEM mode's runs, run (--design): paper, or a CSV of runs with the study's three factors.
  /// Each run goes on the bed of its cone index (`beds`), one sweep per bed in DIR/dem/ci_<MPa>
  /// (ntsu doe --soil-model dem: resumable per run and inside a run), and their table is
  /// DIR/dem/dem_results.csv, read as `results` is.
  std::optional<std::string> design;
  /// --bed [LEVEL=]FILE, one per cone-index level of the design: a bed of the study's sets stands
  /// for its set's level (scaled_1 0.12, calibrated 0.18, scaled_2 0.25 MPa; LEVEL, when given, must
  /// be it); a bed made with --params needs its LEVEL (MPa).
  std::vector<std::string> beds;
  /// The surrogate side's cards and settings; the DEM side's runs take the same settings, and
  /// its DEM-mode options from base.dem (its bed_file and set are not used: see `beds`).
  SimulateOptions base{};
  std::filesystem::path out_dir = "ntsu-validate";
  int jobs = 0;            ///< threads of the surrogate runs (0: all cores)
  /// Seeds per surrogate run (1-1000): its metrics are the means over seeds seed .. seed + R - 1
  /// (ntsu doe --replicates, common random numbers); the DEM side's runs are one bed each.
  int replicates = 1;
  bool progress = true;        ///< the DEM runs' progress bar (on a terminal)
  bool handle_signals = true;  ///< Ctrl-C / SIGTERM stop the DEM runs at a checkpoint
};
struct DemValidationReport {
  std::string text;          ///< what the command prints
  bool interrupted = false;  ///< the DEM runs were stopped: the same command resumes them
};
/// ntsu validate --against dem: runs the surrogate on the DEM table's runs (a sweep in DIR/surrogate),
/// compares them metric by metric with compare_tables (the DEM as the reference), checks issue 11's
/// goals, writes DIR/validation_dem.{txt,json,csv}, DIR/dem_runs.csv, DIR/design.csv and, when
/// gnuplot is installed, the 1:1 and main-effect plots in DIR/plots. With `design` it first runs
/// the DEM mode on the design's runs (see `design`). Bad input throws before anything is written
/// or run: with `design`, every DEM run is checked on its bed first.
[[nodiscard]] DemValidationReport run_validate_against_dem(const DemValidationOptions& options);

struct OptimizeOptions {
  double cone_index_MPa = 0.18;
  double min_depth_mm = 40.0;  ///< furrow depth that must be kept
  double velocity_min_m_per_s = 1.39, velocity_max_m_per_s = 2.5;
  double ssc_min_N_per_mm = 2.0, ssc_max_N_per_mm = 10.0;
  int grid = 7;                ///< points per axis of each refinement level
  int refinements = 2;
  SimulateOptions base{};
  std::filesystem::path out_dir;  ///< empty: print only
  int jobs = 0;
};
/// ntsu optimize: minimizes max_amplitude_mm over (velocity, SSC) within the bounds subject to
/// furrow_depth_mm >= min_depth_mm, by a grid refined around the best feasible point.
[[nodiscard]] std::string run_optimize(const OptimizeOptions& options);

struct DoeReport;
/// The response surfaces of a sweep's own results (ok rows, numeric factors; responses
/// seeding_intensity_mm, vertical_force_N, max_amplitude_mm): writes DIR/rsm.txt and DIR/rsm.json
/// and returns the report, or explains in one line why no surface could be fitted.
[[nodiscard]] std::string doe_response_surfaces(const DoeReport& report, const std::filesystem::path& dir);

}  // namespace ntsu::studies
