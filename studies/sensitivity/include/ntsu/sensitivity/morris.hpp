#pragma once
/// Screening: Morris elementary effects (Morris 1991; mu* and optimized trajectories, Campolongo,
/// Cariboni and Saltelli 2007), for many factors at r (k + 1) model evaluations.
///
/// Grid: each factor's range mapped to [0, 1] and cut into p levels (p even), step
/// Delta = p / (2 (p - 1)) (so every level pairs with the level Delta above or below it). A trajectory
/// starts from a base point whose coordinates are levels of the lower half ({0, 1/(p-1), ...,
/// 1 - Delta}), each moved up by Delta first when its direction is down, and changes one factor at a
/// time by +-Delta in a random order: k + 1 points, one elementary effect per factor,
///   EE_i = (f(x + Delta e_i) - f(x)) / Delta,
/// the change of the response across the factor's whole range (a linear model's EE_i is its
/// coefficient times high - low), so factors with different units compare. Per factor and response
/// over the r trajectories: mu (mean EE), mu* (mean |EE|, the screening measure), sigma (standard
/// deviation, n - 1; nonlinearity or interactions) and a 95% bootstrap percentile interval of mu*
/// (resamples of that factor's elementary effects).
/// Optimized trajectories (candidates M > r): M random trajectories, then r of them chosen for
/// spread (Campolongo 2007: the distance of two trajectories is the sum of the Euclidean distances
/// of all their pairs of points; the design's spread is sqrt of the sum of the squared pairwise
/// distances), greedily: the farthest pair first, then each time the candidate that adds the most
/// squared distance to those chosen (ties: the lowest candidate).
/// Random draws: std::mt19937_64 from the seed (portable draws, support/random.hpp); each bootstrap
/// (response, factor) its own stream derived from the seed. A model that throws at a point (or
/// returns a non-finite value) leaves NaN there; the elementary effects that need it are left out
/// of that factor's measures, and counted.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ntsu/sensitivity/sobol.hpp"

namespace ntsu::studies {

/// The factors and the model are the Sobol study's: a name and [low, high]; values -> responses.
using MorrisFactor = SobolFactor;
using MorrisModel = SobolModel;

struct MorrisOptions {
  std::size_t trajectories = 20;  ///< r, >= 2
  int levels = 4;                 ///< p: even, >= 2
  std::size_t candidates = 0;     ///< M: 0 = r random trajectories; else M > r, the optimized r of M
  int bootstrap = 1000;           ///< resamples for the interval of mu* (0: none)
  std::uint64_t seed = 1;         ///< the trajectories and the bootstrap
  int jobs = 0;                   ///< threads (0: all cores); results do not depend on it
};

/// One trajectory on the unit grid: k + 1 points; step s (1..k) changes factor order[s - 1].
struct MorrisTrajectory {
  std::vector<std::vector<double>> points;
  std::vector<std::size_t> order;
};

struct MorrisDesign {
  double delta = 0.0;                         ///< Delta on the unit grid
  std::vector<MorrisTrajectory> trajectories; ///< r of them
  std::vector<std::size_t> chosen;            ///< with candidates: the chosen candidates' numbers
  double spread = 0.0;  ///< Campolongo's D of the r trajectories (NaN: not computed, r^2 k^3 / 2 > 2e10)
};

struct MorrisEffect {
  double mu = 0.0, mu_star = 0.0, sigma = 0.0;  ///< NaN without elementary effects (sigma: fewer than 2)
  double mu_star_ci_low = 0.0, mu_star_ci_high = 0.0;  ///< equal to mu* without bootstrap
  std::size_t effects = 0;   ///< elementary effects used, of r
  std::size_t left_out = 0;  ///< those left out (a point that failed or gave NaN)
};

struct MorrisResponse {
  std::string response;
  std::vector<MorrisEffect> factors;  ///< per factor, in the factors' order
};

struct MorrisResult {
  std::vector<MorrisFactor> factors;
  std::vector<std::string> responses;
  MorrisOptions options;
  MorrisDesign design;
  std::size_t evaluations = 0;         ///< r (k + 1)
  std::size_t failed_evaluations = 0;  ///< points where the model threw
  std::vector<MorrisResponse> effects; ///< per response
};

/// Every problem with the inputs, each naming the option or factor and the allowed range (empty:
/// fine): levels odd or outside [2, 1000], trajectories outside [2, 100000], candidates neither 0
/// nor in (trajectories, 10000] (nor so many that the M^2 (k + 1)^2 k / 2 terms of the distances
/// pass 2e10), fewer than 2 factors (or more than 10000), bounds not low < high, bootstrap outside
/// [0, 100000].
[[nodiscard]] std::vector<std::string> morris_problems(const std::vector<MorrisFactor>& factors,
                                                       const MorrisOptions& o);

/// The trajectories (on the unit grid), drawn from the seed; optimized with candidates > 0.
/// Throws InputError for morris_problems().
[[nodiscard]] MorrisDesign morris_design(const std::vector<MorrisFactor>& factors, const MorrisOptions& o);

/// Campolongo's distance of two trajectories: the sum of the Euclidean distances of all pairs.
[[nodiscard]] double trajectory_distance(const MorrisTrajectory& a, const MorrisTrajectory& b);

/// Evaluates the model at the design's r (k + 1) points, scaled to the factors' ranges (on the one
/// job pool; deterministic whatever the thread count), and computes the measures.
/// Throws InputError for morris_problems().
[[nodiscard]] MorrisResult morris_effects(const std::vector<MorrisFactor>& factors,
                                          const std::vector<std::string>& responses, const MorrisModel& model,
                                          const MorrisOptions& o);

}  // namespace ntsu::studies
