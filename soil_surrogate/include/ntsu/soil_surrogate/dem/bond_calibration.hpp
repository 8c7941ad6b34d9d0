#pragma once
/// Calibration of the bond-parameter scale s (all four bond stiffnesses and strengths multiplied by
/// s together, as in the study's Table 3) so that the mean cone-index profile of several packings
/// matches a target profile.
///
/// The level of a profile m against the target t is L = sum m_d t_d / sum t_d^2 over the target's
/// depths (the least-squares multiple of the target closest to m); the search solves log L(s) = 0 by
/// secants in log s (a power law L ~ s^p is a straight line there), starting from p = 1.

#include <functional>
#include <vector>

#include "ntsu/soil_surrogate/dem/cone_test.hpp"

namespace ntsu::soil_surrogate::dem {

struct CalibrationTarget {
  std::vector<double> depth_mm, ci_MPa;
};

struct CalibrationSettings {
  double initial_scale = 1.0;
  double tolerance = 0.02;      ///< converged when |L - 1| < tolerance
  int max_evaluations = 8;
  double min_scale = 1e-3, max_scale = 1e3;
};

/// One evaluation: the mean over seeds, and its spread, at the target's depths.
struct CalibrationEvaluation {
  double scale = 0.0;
  std::vector<double> ci_mean_MPa, ci_sd_MPa;  ///< per target depth
  std::vector<double> seed_mean_0_100mm_MPa;   ///< per seed
  double level = 0.0;                          ///< L
  double rms_error_MPa = 0.0;                  ///< of the mean profile against the target
  std::vector<ConeIndexCurve> curves;          ///< per seed
};

struct CalibrationResult {
  std::vector<CalibrationEvaluation> evaluations;
  std::size_t best = 0;  ///< index of the evaluation with L closest to 1
  bool converged = false;
  bool stopped = false;  ///< the profile function asked to stop
  [[nodiscard]] const CalibrationEvaluation& best_evaluation() const { return evaluations.at(best); }
};

/// Cone-index curves of every seed at bond scale s; an empty result asks the search to stop.
using ProfileFunction = std::function<std::vector<ConeIndexCurve>(double scale)>;

/// Throws std::invalid_argument when the target is empty, unsorted or not positive.
[[nodiscard]] CalibrationResult calibrate_bond_scale(const CalibrationTarget& target, const ProfileFunction& profiles,
                                                     const CalibrationSettings& settings);

/// The evaluation of one set of curves against the target (used by the search, and to report).
[[nodiscard]] CalibrationEvaluation evaluate_against(const CalibrationTarget& target, double scale,
                                                     std::vector<ConeIndexCurve> curves);

/// Value of a curve's smoothed CI at a depth (linear between samples; NaN outside the record).
[[nodiscard]] double smoothed_at(const ConeIndexCurve& c, double depth_mm);

}  // namespace ntsu::soil_surrogate::dem
