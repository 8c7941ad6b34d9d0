#pragma once
/// Global sensitivity: Sobol indices by Saltelli sampling on a randomized Sobol sequence (issue 13).
///
/// Sampling (Saltelli 2002, 2010): two N x k matrices A and B from the 2k-dimensional Sobol
/// sequence (GSL's gsl_qrng_sobol, randomized by a digital shift: each coordinate's 30 bits XORed
/// with a mask drawn from the seed), scaled to each factor's [low, high]; AB_i is A with column i
/// from B, BA_i is B with column i from A (for the second-order indices). Model evaluations:
/// N (k + 2), or N (2k + 2) with the second-order indices.
/// Estimators, with V the variance of f over [A; B] and f centred on its mean over [A; B]:
///   first order  S_i   = mean(f(B) (f(AB_i) - f(A))) / V            (Saltelli 2010)
///   total order  ST_i  = mean((f(A) - f(AB_i))^2) / (2 V)            (Jansen 1999)
///   second order S_ij  = mean(f(BA_i) f(AB_j) - f(A) f(B)) / V - S_i - S_j   (Saltelli 2002)
/// Confidence intervals: the 2.5 and 97.5 percentiles over bootstrap resamples of the N rows.
/// A model that throws at a point leaves NaN there; rows with a NaN in a response are left out of
/// that response's indices (and counted).

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace ntsu::studies {

struct SobolFactor {
  std::string name;
  double low = 0.0, high = 1.0;  ///< uniform over [low, high], low < high
};

struct SobolOptions {
  std::size_t samples = 1024;  ///< N: a power of 2, >= 16
  int bootstrap = 100;         ///< resamples for the confidence intervals (0: none)
  std::uint64_t seed = 1;      ///< the sequence's digital shift and the bootstrap
  int jobs = 0;                ///< threads of the model evaluations (0: all cores)
  bool second_order = true;
};

/// The model: the factors' values (in the order of the factors) -> one value per response.
using SobolModel = std::function<std::vector<double>(const std::vector<double>& x)>;

struct SobolIndex {
  double value = 0.0, ci_low = 0.0, ci_high = 0.0;  ///< CI equal to value without bootstrap
};

struct SobolConvergence {
  std::size_t samples = 0;  ///< the first n rows of the sequence
  std::vector<double> first, total;
};

struct SobolResponse {
  std::string response;
  std::size_t rows_used = 0;  ///< of N (rows with a NaN left out)
  double mean = 0.0, variance = 0.0;
  std::vector<SobolIndex> first, total;       ///< per factor
  std::vector<std::vector<SobolIndex>> second;  ///< [i][j], i < j (empty without second order)
  std::vector<SobolConvergence> convergence;  ///< N/8, N/4, N/2, N (those >= 16)
};

struct SobolResult {
  std::vector<SobolFactor> factors;
  std::vector<std::string> responses;
  SobolOptions options;
  std::size_t evaluations = 0;
  std::size_t failed_evaluations = 0;  ///< points where the model threw
  std::vector<SobolResponse> indices;  ///< per response
};

/// The model's values at every point, evaluated on the one job pool (each point its own slot, so
/// the values do not depend on the thread count); a point where the model throws gets NaN for
/// every response and is counted. Both methods (Sobol, Morris) evaluate through it.
struct ModelValues {
  std::vector<std::vector<double>> y;  ///< per point, one value per response
  std::size_t failed = 0;              ///< points where the model threw
};
[[nodiscard]] ModelValues evaluate_model(const SobolModel& model, const std::vector<std::vector<double>>& points,
                                         std::size_t responses, int jobs);

/// The 2.5 and 97.5 percentiles (linear interpolation) of the finite values of x, the bootstrap
/// interval of both methods; NaN, NaN when none is finite.
[[nodiscard]] std::pair<double, double> percentile_interval(std::vector<double> x);

/// Every problem with the inputs, each naming the option or factor and the allowed range
/// (empty: fine): N not a power of 2 or below 16, fewer than 2 factors, bounds not low < high,
/// a negative bootstrap count, more than 20 factors (GSL's Sobol sequence has 40 dimensions).
[[nodiscard]] std::vector<std::string> sobol_problems(const std::vector<SobolFactor>& factors, const SobolOptions& o);

/// The Saltelli sample: rows of factor values, in the order A, B, AB_1..AB_k[, BA_1..BA_k].
[[nodiscard]] std::vector<std::vector<double>> saltelli_sample(const std::vector<SobolFactor>& factors,
                                                               const SobolOptions& o);

/// Evaluates the model on the Saltelli sample (on the one job pool; deterministic whatever the
/// thread count) and estimates the indices. Throws InputError for sobol_problems().
[[nodiscard]] SobolResult sobol_indices(const std::vector<SobolFactor>& factors,
                                        const std::vector<std::string>& responses, const SobolModel& model,
                                        const SobolOptions& o);

}  // namespace ntsu::studies
