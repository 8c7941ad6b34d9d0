#pragma once
/// Full quadratic response surfaces and their ANOVA (`ntsu rsm`), on any table of runs.
///
/// Coding. Each factor X_i is coded x_i = (X_i - centre_i) / half_range_i, by default with
/// centre = (max + min) / 2 and half_range = (max - min) / 2 of the factor's column (so the data
/// span x = -1 .. +1); RsmSpec::coding may fix them instead (e.g. a central composite design coded
/// on its factorial points, axial points at +-alpha).
///
/// Model, k factors lettered A, B, C, ... (p = 1 + 2k + k(k-1)/2 terms, 10 for k = 3), in the order
///   y = b0 + sum_i b_i x_i + sum_{i<j} b_ij x_i x_j + sum_i b_ii x_i^2 + e
///   terms:  Intercept | A, B, C | AB, AC, BC | A^2, B^2, C^2.
/// Aliased terms. A term whose column of the model matrix X (n runs x p terms) is a linear
/// combination of the columns before it in that order (relative residual after Gram-Schmidt
/// against them below 1e-8) cannot be estimated from the design; it is dropped ("aliased", as
/// Design-Expert calls it) and the rest is fitted. Lower-order terms are therefore kept first. The
/// reference calibration table (12 runs at 8 distinct settings) is an example: only 8 of the 10
/// terms are estimable.
///
/// Least squares on the kept terms (Householder QR, GSL): X = Q R, b = R^-1 Q^T y,
///   fitted yhat = X b, residual e = y - yhat, SSE = sum e^2, df_E = n - p, MSE = SSE / df_E,
///   se(b_j) = sqrt(MSE [(X^T X)^-1]_jj), t_j = b_j / se(b_j),
///   p_j = 2 Q_t(|t_j|; df_E) (two-sided, Student t).
/// ANOVA:
///   SST = sum (y - ybar)^2 (corrected total, df n - 1),
///   SSM = sum (yhat - ybar)^2 = SST - SSE (df p - 1), F_model = (SSM / (p - 1)) / MSE;
///   every F has its p from the F distribution, p = Q_F(F; df, df_E);
///   partial (type III) SS of term j = the increase of SSE when j alone is dropped
///     = b_j^2 / [(X^T X)^-1]_jj, df 1, F = SS_j / MSE = t_j^2;
///   pure error: runs with identical factor values (exactly equal cells) form groups g,
///     SS_PE = sum_g sum_{i in g} (y_i - ybar_g)^2, df_PE = n - m (m distinct settings);
///   lack of fit: SS_LOF = SSE - SS_PE, df_LOF = m - p, F_LOF = MS_LOF / MS_PE when both df > 0
///     and MS_PE > 0.
/// Fit statistics: R^2 = 1 - SSE/SST, adjusted R^2 = 1 - MSE / (SST / (n - 1)),
///   leverage h_ii = sum_{k<p} Q_ik^2, PRESS = sum (e_i / (1 - h_ii))^2 (the leave-one-out
///   prediction errors), predicted R^2 = 1 - PRESS / SST; std dev = sqrt(MSE), mean = ybar,
///   C.V. % = 100 std dev / |ybar|.
///   A run with leverage 1 (1 - h_ii < 1e-10: e.g. the only run at a setting when the model has a
///   term per distinct setting) is interpolated exactly and cannot be predicted without itself:
///   PRESS and predicted R^2 are then undefined (absent, JSON null) and those runs are listed, as
///   Design-Expert does ("case(s) with leverage of 1.0000: PRESS statistic not defined").
///   Any statistic with a zero denominator (SST = 0, MSE = 0, ybar = 0) is likewise absent.
/// Main effects: the model's prediction at coded x_i = -1, 0, +1 with every other factor at 0, and
///   the mean response of the data at each distinct value of the factor.
/// Ranking of factors by influence: the sum of the partial SS of every kept term that contains the
///   factor (its linear term, its square and each interaction it is part of), largest first; it
///   is also given as a percentage of the sum over all factors. (On a badly conditioned design the
///   partial SS can all be small beside the model SS; the range of each main-effect prediction is
///   reported beside it for reading.)
/// Requirements (else RsmError naming the response and the counts): after dropping aliased terms
///   df_E = n - p >= 2.
/// Replicated runs (a table with a column `replicates`, e.g. `ntsu doe --replicates`, and per
///   response Y a column Y_sd): row i holds the mean ybar_i of R_i observations with sample sd s_i
///   (empty allowed when R_i = 1). Everything above is then the fit on the N = sum R_i
///   observations: the least squares of the means weighted by R_i (rows scaled by sqrt(R_i)), and
///   with W_i = (R_i - 1) s_i^2 the observations' scatter about their mean,
///     SSE = sum R_i (ybar_i - yhat_i)^2 + sum W_i, df_E = N - p,
///     SST = sum R_i (ybar_i - ybar)^2 + sum W_i (ybar = sum R_i ybar_i / N), df N - 1,
///     SS_PE = sum_g [sum_{i in g} W_i + sum_{i in g} R_i (ybar_i - ybar_g)^2] over groups g of rows
///     with identical settings (ybar_g weighted by R_i), df_PE = sum_g (N_g - 1) = N - m,
///     leverage of each observation of row i = h_i / R_i (h_i of the scaled row), PRESS =
///     sum [R_i (ybar_i - yhat_i)^2 + W_i] / (1 - h_i / R_i)^2, level means weighted by R_i.
///   Coefficients, SS, df, F and p equal those of the table of individual observations (tested).

#include "ntsu/errors.hpp"
#include <cstddef>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "ntsu/field_data/table.hpp"

namespace ntsu::studies {

/// The one CSV table reader (field_data/) is the studies' table type too.
using field_data::Table;
using field_data::TableError;

/// Bad factor or response names, a design that cannot be fitted: the input's fault (exit code 2).
class RsmError : public InputError {
 public:
  using InputError::InputError;
};

/// The output directory cannot be created or written (exit code 4).
class RsmOutputError : public OutputError {
 public:
  using OutputError::OutputError;
};

/// How a factor is coded: x = (X - centre) / half_range. min/max are the data's.
struct FactorCoding {
  std::string name;
  double centre = 0.0;
  double half_range = 1.0;
  double min = 0.0;
  double max = 0.0;
};

enum class TermKind { intercept, linear, interaction, square };

struct ModelTerm {
  std::string label;  ///< "Intercept", "A", "AB", "A^2"
  TermKind kind = TermKind::intercept;
  std::size_t i = 0;  ///< factor index (linear, square; first of an interaction)
  std::size_t j = 0;  ///< second factor of an interaction
};

/// The full quadratic's terms for k factors, in the model order above.
[[nodiscard]] std::vector<ModelTerm> quadratic_terms(std::size_t factor_count);
/// "A", "B", ... "Z" for factor index 0..25.
[[nodiscard]] std::string factor_letter(std::size_t index);

struct Coefficient {
  std::string term;
  double estimate = 0.0;  ///< in coded factors
  std::optional<double> standard_error, t, p;
};

struct AnovaRow {
  std::string source;
  double sum_of_squares = 0.0;
  std::size_t df = 0;
  std::optional<double> mean_square, F, p;
};

struct FitStatistics {
  std::optional<double> r_squared, adjusted_r_squared, predicted_r_squared, press;
  std::optional<double> std_dev, cv_percent;
  double mean = 0.0;
  /// 0-based data rows with h_ii = 1 (1-based in rsm.txt and rsm.json)
  std::vector<std::size_t> leverage_one_runs;
};

struct LevelMean {
  double level = 0.0;  ///< natural units
  double coded = 0.0;
  double mean = 0.0;
  std::size_t runs = 0;
};

struct MainEffect {
  std::string factor;
  double predicted_minus = 0.0, predicted_centre = 0.0, predicted_plus = 0.0;  ///< x = -1, 0, +1
  std::vector<LevelMean> level_means;                                          ///< ascending level
};

struct FactorInfluence {
  std::string factor;
  std::string letter;
  double partial_ss = 0.0;  ///< sum of the partial SS of the terms containing the factor
  std::optional<double> share_percent;
  double main_effect_range = 0.0;  ///< max - min of the main-effect predictions (information)
};

/// A coefficient of the fitted polynomial in natural (uncoded) units.
struct ActualCoefficient {
  std::string term;  ///< "Intercept", "X", "X*Y", "X^2" with the factor names
  double value = 0.0;
};

struct ResponseSurface {
  std::string response;
  std::size_t runs = 0;          ///< table rows
  std::size_t observations = 0;  ///< runs, or with replicates the sum of the counts
  std::vector<ModelTerm> terms;            ///< the full quadratic
  std::vector<std::string> aliased_terms;  ///< dropped, not estimable
  std::vector<std::size_t> kept_terms;    ///< fitted terms: coefficients[c] is terms[kept_terms[c]]
  std::vector<Coefficient> coefficients;  ///< kept terms, model order
  std::vector<ActualCoefficient> actual_coefficients;  ///< kept terms, natural units
  AnovaRow model;
  std::vector<AnovaRow> term_rows;  ///< partial SS of each kept term but the intercept
  AnovaRow residual;
  std::optional<AnovaRow> lack_of_fit, pure_error;  ///< absent without replicates (df_PE = 0)
  AnovaRow total;
  FitStatistics fit;
  std::vector<MainEffect> main_effects;
  std::vector<FactorInfluence> ranking;             ///< most influential first
  std::vector<double> fitted, residuals, leverage;  ///< per run

  /// The fitted model at coded factors x (one per factor).
  [[nodiscard]] double predict_coded(const std::vector<double>& x) const;
};

/// What to fit on a table.
struct RsmSpec {
  std::vector<std::string> factors;    ///< column names, in letter order A, B, ...
  std::vector<std::string> responses;  ///< column names
  /// Optional fixed coding of some factors (by name); the others are coded on the data's range.
  std::vector<FactorCoding> coding;
  /// A table with a kReplicatesColumn column (not a factor or response) holds means of
  /// replicates (see above); false: every row is one observation, those columns are ignored.
  bool use_replicates = true;

  /// Every problem with the names against the table, each naming the name (empty: fine).
  [[nodiscard]] std::vector<std::string> validate(const Table& table) const;
};

/// The column of replicate counts (ntsu doe --replicates).
inline constexpr const char* kReplicatesColumn = "replicates";

struct RsmStudy {
  std::string source;  ///< the table's source
  std::size_t runs = 0;
  bool replicated = false;       ///< rows are means of replicates (kReplicatesColumn)
  std::size_t observations = 0;  ///< sum of the replicate counts (runs without replicates)
  std::vector<std::string> factors, responses;
  std::vector<FactorCoding> coding;       ///< per factor
  std::vector<ResponseSurface> surfaces;  ///< per response
};

/// Fits every response. Throws RsmError (names, design) or TableError (cells).
[[nodiscard]] RsmStudy fit_rsm(const Table& table, const RsmSpec& spec);

/// The readable report (rsm.txt).
[[nodiscard]] std::string rsm_text(const RsmStudy& study);
/// Every number (rsm.json); `version` is recorded as "ntsu_version".
[[nodiscard]] nlohmann::ordered_json rsm_json(const RsmStudy& study, std::string_view version);

struct RsmOptions {
  std::filesystem::path input;
  std::vector<std::string> factors, responses;
  std::filesystem::path out_dir = "ntsu-out";
  std::string version = "ntsu";
  std::vector<FactorCoding> coding;  ///< as RsmSpec::coding
};

/// `ntsu rsm`: reads the table, fits every response, then creates out_dir and writes
/// out_dir/rsm.txt and out_dir/rsm.json (each written beside its final name and renamed when both
/// are complete; nothing is written when the input is bad). Returns the text report.
/// Throws TableError or RsmError (bad input), RsmOutputError (directory or write failure).
[[nodiscard]] std::string run_rsm(const RsmOptions& options);

}  // namespace ntsu::studies
