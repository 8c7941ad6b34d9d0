#pragma once
/// Fitting the surrogate's force laws (MODEL.md section 5) to the steady forces of virtual tool
/// tests (issue 11, item 1: `ntsu calibrate --forces`).
///
/// Given the card's cone-index profile and a body's geometry, every law is linear in its
/// coefficients:
///   opener vertical  F_v = N_v X (1 + beta_v v^2) (d / d_ref)^p_v,  X = w_o CIbar(d) l(R_o, d)
///   opener draft     F_h = N_h Y (1 + beta_h v^2) (d / d_ref)^p_h,  Y = w_o CIbar(d) d
///   wheel vertical   F_v = N_w Z,                   Z = b CIbar(z) l(r, z)   (rigid wheel, sinkage z)
///   wheel draft      F_h = c_rr F_v sqrt(z / (2 r - z))
/// so each is a linear least-squares problem in (N, N beta). Its regressors X, Y, Z are the law
/// itself, SurrogateSoil::reaction, evaluated with unit coefficients and no heterogeneity: the
/// fit and the runtime cannot disagree on the law's form. The opener's depth exponents p (d_ref =
/// kOpenerReferenceDepth_m) make it nonlinear: each is found by a golden-section search of the
/// least-squares residual over p in [-1.5, 4] (its standard error from that residual's curvature),
/// with three depths or more; with fewer, the base card's p is kept. With one speed only, beta
/// cannot be told from N; it is then kept at the base card's value and only N is fitted (`fitted`
/// false on the kept coefficient).

#include <string>
#include <vector>

#include "ntsu/model/soil_interface.hpp"
#include "ntsu/soil_surrogate/soil_card.hpp"
#include "ntsu/soil_surrogate/surrogate_soil.hpp"

namespace ntsu::soil_surrogate {

/// One steady tool test: a body held at a depth (opener) or sinkage (wheel) below the mean
/// surface, moving at a speed; the mean forces over the steady part of its travel.
struct ToolPoint {
  SoilPart part = SoilPart::opener;
  double depth_m = 0.0;
  double speed_m_per_s = 0.0;
  double vertical_N = 0.0;
  double draft_N = 0.0;
  double vertical_sd_N = 0.0;  ///< the vertical force's standard deviation over the same travel
};

struct FittedCoefficient {
  std::string key;  ///< the soil card's key, e.g. "opener.bearing_coefficient"
  double value = 0.0;
  double standard_error = 0.0;  ///< NaN when the fit has no residual degrees of freedom
  bool fitted = true;           ///< false: kept from the base card (not identifiable from the points)
};

struct LawFit {
  std::string law;  ///< "opener" or "wheel"
  std::vector<FittedCoefficient> coefficients;
  std::vector<std::size_t> points;              ///< indices into the fitted points
  std::vector<double> vertical_law_N, draft_law_N;  ///< the fitted law at each of those points
  double vertical_rms_N = 0.0, draft_rms_N = 0.0;   ///< of the residuals (measured - law)
  double vertical_r2 = 0.0, draft_r2 = 0.0;         ///< 1 - SS_res / SS_tot (NaN with < 2 points)
  /// Diagnostic of the law's depth form: the slope of log(measured / law) against log(depth) of the
  /// vertical force (0: the law's depth dependence is right; p: the data want a further d^p; about 0
  /// once the opener's exponent is fitted).
  double vertical_depth_exponent_residual = 0.0;
};

/// Fits the opener law (SoilPart::opener points) or the wheel law (gauge- and press-wheel points
/// together: one card section for both) to `points`. `base` gives the profile and the coefficients
/// that are not fitted; `bodies` the geometry (model::soil_body_geometry). Throws InputError when
/// there are no points of the law, a point is not finite or not in soil, or the law is zero at a
/// point (so that nothing can be fitted).
[[nodiscard]] LawFit fit_law(const std::string& law, const std::vector<ToolPoint>& points, const SoilCard& base,
                             const model::SoilBodies& bodies);

/// The soil's heterogeneity as the opener's tool tests show it. The card's field multiplies the law
/// at each point by a lognormal factor of mean 1 and coefficient of variation cv, so at a constant
/// depth the force's sd is cv times its mean. cv is the least-squares slope, through the origin, of
/// the tests' vertical sd on their mean force (sum sd F / sum F^2), which weights the deep tests,
/// where the unit works, over the shallow ones. Only the opener's tests count: it carries most of
/// the unit's weight, and the wheels' sd holds their rolling chatter too.
struct FluctuationFit {
  double cv = 0.0;         ///< the fitted coefficient of variation
  std::size_t tests = 0;   ///< opener tests used
  double rms_N = 0.0;      ///< rms of sd - cv F over those tests
  double cv_min = 0.0, cv_max = 0.0;  ///< the tests' own sd / F, smallest and largest
};
/// tests == 0 (and cv 0) when no opener test has a positive mean force: nothing to fit.
[[nodiscard]] FluctuationFit fit_fluctuation(const std::vector<ToolPoint>& points);

/// The base card with each fit's fitted coefficients written in.
[[nodiscard]] SoilCard apply_fits(const SoilCard& base, const std::vector<LawFit>& fits);

/// The law's steady forces for a point (with the card's coefficients, no heterogeneity, no damping):
/// what a fitted card predicts for a tool test.
[[nodiscard]] SoilReaction steady_law(const SoilCard& card, const model::SoilBodies& bodies, const ToolPoint& p);

}  // namespace ntsu::soil_surrogate
