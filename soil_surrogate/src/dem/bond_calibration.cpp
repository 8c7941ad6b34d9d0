#include "ntsu/errors.hpp"
#include "ntsu/soil_surrogate/dem/bond_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace ntsu::soil_surrogate::dem {

double smoothed_at(const ConeIndexCurve& c, double depth_mm) {
  const auto& d = c.depth_mm;
  if (d.empty() || depth_mm < d.front() || depth_mm > d.back()) return std::numeric_limits<double>::quiet_NaN();
  const auto hi = std::lower_bound(d.begin(), d.end(), depth_mm);
  const auto k = static_cast<std::size_t>(hi - d.begin());
  if (k == 0) return c.ci_smoothed_MPa[0];
  const double w = (depth_mm - d[k - 1]) / (d[k] - d[k - 1]);
  return (1.0 - w) * c.ci_smoothed_MPa[k - 1] + w * c.ci_smoothed_MPa[k];
}

CalibrationEvaluation evaluate_against(const CalibrationTarget& target, double scale, std::vector<ConeIndexCurve> curves) {
  CalibrationEvaluation e;
  e.scale = scale;
  const std::size_t nd = target.depth_mm.size();
  const double ns = static_cast<double>(curves.size());
  e.ci_mean_MPa.assign(nd, 0.0);
  e.ci_sd_MPa.assign(nd, 0.0);
  for (std::size_t k = 0; k < nd; ++k) {
    double s = 0.0, s2 = 0.0;
    for (const auto& c : curves) {
      const double v = smoothed_at(c, target.depth_mm[k]);
      s += v;
      s2 += v * v;
    }
    e.ci_mean_MPa[k] = s / ns;
    e.ci_sd_MPa[k] = curves.size() > 1 ? std::sqrt(std::max(0.0, (s2 - s * s / ns) / (ns - 1.0))) : 0.0;
  }
  for (const auto& c : curves) e.seed_mean_0_100mm_MPa.push_back(c.mean_0_100mm_MPa);
  double mt = 0.0, tt = 0.0, err = 0.0;
  for (std::size_t k = 0; k < nd; ++k) {
    mt += e.ci_mean_MPa[k] * target.ci_MPa[k];
    tt += target.ci_MPa[k] * target.ci_MPa[k];
    err += (e.ci_mean_MPa[k] - target.ci_MPa[k]) * (e.ci_mean_MPa[k] - target.ci_MPa[k]);
  }
  e.level = mt / tt;
  e.rms_error_MPa = std::sqrt(err / static_cast<double>(nd));
  e.curves = std::move(curves);
  return e;
}

CalibrationResult calibrate_bond_scale(const CalibrationTarget& target, const ProfileFunction& profiles,
                                       const CalibrationSettings& settings) {
  if (target.depth_mm.empty() || target.depth_mm.size() != target.ci_MPa.size())
    throw InputError("calibration target: needs depths and cone indices of equal, non-zero length");
  for (std::size_t k = 0; k < target.depth_mm.size(); ++k) {
    if (!(target.ci_MPa[k] > 0.0) || !std::isfinite(target.ci_MPa[k]))
      throw InputError("calibration target: every ci_MPa must be > 0");
    if (k > 0 && !(target.depth_mm[k] > target.depth_mm[k - 1]))
      throw InputError("calibration target: depth_mm must increase");
  }
  if (!(settings.initial_scale >= settings.min_scale && settings.initial_scale <= settings.max_scale))
    throw InputError("calibration: the initial scale lies outside the allowed range");

  CalibrationResult r;
  const auto evaluate = [&](double s) {
    std::vector<ConeIndexCurve> curves = profiles(s);
    if (curves.empty()) {
      r.stopped = true;
      return false;
    }
    r.evaluations.push_back(evaluate_against(target, s, std::move(curves)));
    const auto& e = r.evaluations.back();
    if (!(e.level > 0.0) || !std::isfinite(e.level))
      throw std::runtime_error("calibration: the cone read no force at the target depths (scale " + std::to_string(s) + ")");
    const auto dist = [](const CalibrationEvaluation& x) { return std::abs(std::log(x.level)); };
    if (dist(e) < dist(r.evaluations[r.best])) r.best = r.evaluations.size() - 1;
    return true;
  };

  double s0 = settings.initial_scale;
  if (!evaluate(s0)) return r;
  double g0 = std::log(r.evaluations.back().level);
  double p = 1.0;  // exponent of the power law L ~ s^p
  // the bracket of the root seen so far (log s where log L < 0 and > 0)
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  (g0 < 0 ? lo : hi) = std::log(s0);
  while (std::abs(r.best_evaluation().level - 1.0) >= settings.tolerance &&
         static_cast<int>(r.evaluations.size()) < settings.max_evaluations) {
    double ls = std::log(s0) - g0 / p;
    if (std::isfinite(lo) && std::isfinite(hi) && (ls <= lo || ls >= hi)) ls = 0.5 * (lo + hi);  // keep to the bracket
    const double s1 = std::clamp(std::exp(ls), settings.min_scale, settings.max_scale);
    if (s1 == s0) break;  // pinned at a bound of the range
    if (!evaluate(s1)) return r;
    const double g1 = std::log(r.evaluations.back().level);
    (g1 < 0 ? lo : hi) = std::log(s1);
    const double slope = (g1 - g0) / (std::log(s1) - std::log(s0));
    p = slope > 0.05 ? slope : 1.0;  // the level grows with the scale; a noisy slope falls back to 1
    s0 = s1;
    g0 = g1;
  }
  r.converged = std::abs(r.best_evaluation().level - 1.0) < settings.tolerance;
  return r;
}

}  // namespace ntsu::soil_surrogate::dem
