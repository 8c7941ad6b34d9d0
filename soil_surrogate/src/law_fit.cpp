#include "ntsu/soil_surrogate/law_fit.hpp"

#include <Eigen/Dense>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "ntsu/errors.hpp"

namespace ntsu::soil_surrogate {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

model::SoilBody body_of(SoilPart part) {
  switch (part) {
    case SoilPart::opener: return model::SoilBody::opener;
    case SoilPart::gauge_wheel: return model::SoilBody::gauge_wheels;
    case SoilPart::press_wheel: return model::SoilBody::press_wheel;
  }
  return model::SoilBody::opener;
}

const char* part_name(SoilPart part) {
  switch (part) {
    case SoilPart::opener: return "opener";
    case SoilPart::gauge_wheel: return "gauge wheel";
    case SoilPart::press_wheel: return "press wheel";
  }
  return "?";
}

/// The law's reaction at a steady point: no heterogeneity, no roughness, no depth rate, no tyre.
SoilReaction law_at(const SoilCard& card, const model::SoilBodies& bodies, const ToolPoint& p) {
  TerrainSettings flat;
  flat.heterogeneity = false;
  flat.length_m = 1.0;
  const SurrogateSoil soil(card, flat, bodies, p.speed_m_per_s);
  const model::SoilBodyGeometry& g = bodies[static_cast<std::size_t>(body_of(p.part))];
  SoilContactQuery q;
  q.part = p.part;
  q.depth_m = p.depth_m;
  q.forward_speed_m_per_s = p.speed_m_per_s;
  q.radius_m = g.radius_m;
  q.width_m = g.width_m;
  q.tyre_stiffness_N_per_m = 0.0;  // the tool test's sinkage is the soil's own
  return soil.reaction(q);
}

struct LinearFit {
  Eigen::VectorXd beta;
  Eigen::MatrixXd covariance;  ///< s^2 (A^T A)^-1; NaN without residual degrees of freedom
  Eigen::VectorXd fitted;
};

LinearFit least_squares(const Eigen::MatrixXd& a, const Eigen::VectorXd& y) {
  LinearFit f;
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  if (qr.rank() < a.cols()) throw InputError("force-law fit: the points do not determine the coefficients (rank deficient)");
  f.beta = qr.solve(y);
  f.fitted = a * f.beta;
  const auto dof = a.rows() - a.cols();
  const Eigen::MatrixXd ata_inv = (a.transpose() * a).inverse();
  if (dof > 0) {
    const double s2 = (y - f.fitted).squaredNorm() / static_cast<double>(dof);
    f.covariance = s2 * ata_inv;
  } else {
    f.covariance = Eigen::MatrixXd::Constant(a.cols(), a.cols(), kNaN);
  }
  return f;
}

double rms(const Eigen::VectorXd& r) { return r.size() ? std::sqrt(r.squaredNorm() / static_cast<double>(r.size())) : kNaN; }

double r_squared(const Eigen::VectorXd& y, const Eigen::VectorXd& fit) {
  if (y.size() < 2) return kNaN;
  const double mean = y.mean();
  const double tot = (y.array() - mean).square().sum();
  return tot > 0.0 ? 1.0 - (y - fit).squaredNorm() / tot : kNaN;
}

/// N and beta from F = N R (1 + beta v^2) = a R + c R v^2 (a = N, c = N beta); or N alone with
/// beta fixed when the speeds do not vary. Returns the fitted values at the points.
Eigen::VectorXd fit_speed_law(const Eigen::VectorXd& r, const Eigen::VectorXd& v2, const Eigen::VectorXd& y,
                              double fixed_beta, bool fit_beta, const std::string& n_key, const std::string& beta_key,
                              std::vector<FittedCoefficient>& out) {
  if (fit_beta) {
    Eigen::MatrixXd a(r.size(), 2);
    a.col(0) = r;
    a.col(1) = r.cwiseProduct(v2);
    const LinearFit f = least_squares(a, y);
    const double n = f.beta(0), c = f.beta(1);
    if (!(n > 0.0)) throw ComputeError(fmt::format("force-law fit: {} came out {:g}, not > 0", n_key, n));
    const double beta = c / n;
    // delta method for beta = c / n
    const double var_beta = f.covariance(1, 1) / (n * n) + c * c * f.covariance(0, 0) / (n * n * n * n) -
                            2.0 * c * f.covariance(0, 1) / (n * n * n);
    out.push_back({n_key, n, std::sqrt(f.covariance(0, 0)), true});
    out.push_back({beta_key, beta, std::sqrt(std::max(0.0, var_beta)), true});
    return f.fitted;
  }
  const Eigen::VectorXd reg = r.cwiseProduct((1.0 + fixed_beta * v2.array()).matrix());
  Eigen::MatrixXd a(r.size(), 1);
  a.col(0) = reg;
  const LinearFit f = least_squares(a, y);
  if (!(f.beta(0) > 0.0)) throw ComputeError(fmt::format("force-law fit: {} came out {:g}, not > 0", n_key, f.beta(0)));
  out.push_back({n_key, f.beta(0), std::sqrt(f.covariance(0, 0)), true});
  out.push_back({beta_key, fixed_beta, kNaN, false});
  return f.fitted;
}

double depth_exponent_residual(const std::vector<double>& depth, const Eigen::VectorXd& y, const Eigen::VectorXd& law) {
  // least-squares slope of log(y / law) on log(depth)
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < depth.size(); ++i) {
    if (!(y(static_cast<Eigen::Index>(i)) > 0.0 && law(static_cast<Eigen::Index>(i)) > 0.0)) continue;
    const double lx = std::log(depth[i]), ly = std::log(y(static_cast<Eigen::Index>(i)) / law(static_cast<Eigen::Index>(i)));
    sx += lx; sy += ly; sxx += lx * lx; sxy += lx * ly;
    ++n;
  }
  const double den = static_cast<double>(n) * sxx - sx * sx;
  return n >= 2 && den > 1e-12 ? (static_cast<double>(n) * sxy - sx * sy) / den : 0.0;
}

}  // namespace

SoilReaction steady_law(const SoilCard& card, const model::SoilBodies& bodies, const ToolPoint& p) {
  return law_at(card, bodies, p);
}

LawFit fit_law(const std::string& law, const std::vector<ToolPoint>& points, const SoilCard& base,
               const model::SoilBodies& bodies) {
  if (law != "opener" && law != "wheel") throw InputError("force-law fit: law must be opener or wheel (got '" + law + "')");
  LawFit out;
  out.law = law;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const ToolPoint& p = points[i];
    const bool mine = law == "opener" ? p.part == SoilPart::opener : p.part != SoilPart::opener;
    if (!mine) continue;
    if (!(std::isfinite(p.depth_m) && p.depth_m > 0.0 && std::isfinite(p.speed_m_per_s) && p.speed_m_per_s >= 0.0 &&
          std::isfinite(p.vertical_N) && std::isfinite(p.draft_N)))
      throw InputError(fmt::format("force-law fit: point {} ({}) is not a finite point in soil (depth {:g} m, speed {:g} m/s)",
                                   i + 1, part_name(p.part), p.depth_m, p.speed_m_per_s));
    if (!bodies[static_cast<std::size_t>(body_of(p.part))].present)
      throw InputError(fmt::format("force-law fit: point {}: the unit has no {}", i + 1, part_name(p.part)));
    out.points.push_back(i);
  }
  const auto n = static_cast<Eigen::Index>(out.points.size());
  if (n == 0) throw InputError("force-law fit: no points of the " + law + " law");

  // regressors: the law with unit coefficients
  SoilCard unit = base;
  unit.opener.bearing_coefficient = 1.0;
  unit.opener.speed_coefficient_s2_per_m2 = 0.0;
  unit.opener.draft_coefficient = 1.0;
  unit.opener.draft_speed_coefficient_s2_per_m2 = 0.0;
  unit.opener.depth_exponent = 0.0;
  unit.opener.draft_depth_exponent = 0.0;
  unit.wheel.bearing_coefficient = 1.0;
  unit.wheel.rolling_resistance_factor = 1.0;
  Eigen::VectorXd rv(n), rh(n), v2(n), fv(n), fh(n);
  std::vector<double> depth(out.points.size());
  double vmin = std::numeric_limits<double>::infinity(), vmax = -vmin;
  for (Eigen::Index k = 0; k < n; ++k) {
    const ToolPoint& p = points[out.points[static_cast<std::size_t>(k)]];
    const SoilReaction r = law_at(unit, bodies, p);
    if (!(r.vertical_N > 0.0))
      throw InputError(fmt::format("force-law fit: the {} law is zero at point {} (depth {:g} m)", law,
                                   out.points[static_cast<std::size_t>(k)] + 1, p.depth_m));
    rv(k) = r.vertical_N;
    rh(k) = r.horizontal_N;
    v2(k) = p.speed_m_per_s * p.speed_m_per_s;
    fv(k) = p.vertical_N;
    fh(k) = p.draft_N;
    depth[static_cast<std::size_t>(k)] = p.depth_m;
    vmin = std::min(vmin, p.speed_m_per_s);
    vmax = std::max(vmax, p.speed_m_per_s);
  }
  const bool several_speeds = vmax - vmin > 1e-9 * std::max(1.0, vmax);

  Eigen::VectorXd law_v, law_h;
  if (law == "opener") {
    // the depth exponents: a profile search (the rest is linear for a given exponent), when the
    // points hold three depths or more; otherwise the base card's
    std::vector<double> depths = depth;
    std::sort(depths.begin(), depths.end());
    depths.erase(std::unique(depths.begin(), depths.end()), depths.end());
    const bool fit_exponent = depths.size() >= 3;
    const auto fit_with_exponent = [&](const Eigen::VectorXd& r, const Eigen::VectorXd& y, double base_p, double base_beta,
                                       const std::string& n_key, const std::string& beta_key, const std::string& p_key) {
      const auto scaled = [&](double p) {
        Eigen::VectorXd s(n);
        for (Eigen::Index k = 0; k < n; ++k) s(k) = r(k) * std::pow(depth[static_cast<std::size_t>(k)] / kOpenerReferenceDepth_m, p);
        return s;
      };
      const auto sse = [&](double p) {
        std::vector<FittedCoefficient> scratch;
        try {
          return (y - fit_speed_law(scaled(p), v2, y, base_beta, several_speeds, n_key, beta_key, scratch)).squaredNorm();
        } catch (const ComputeError&) {  // N <= 0 at this exponent: not a candidate
          return std::numeric_limits<double>::infinity();
        }
      };
      double p = base_p, se = kNaN;
      if (fit_exponent) {
        // golden section on [-1.5, 4]
        double a = -1.5, b = 4.0;
        const double g = 0.5 * (std::sqrt(5.0) - 1.0);
        double c = b - g * (b - a), d = a + g * (b - a), fc = sse(c), fd = sse(d);
        for (int it = 0; it < 80 && b - a > 1e-10; ++it) {
          if (fc < fd) { b = d; d = c; fd = fc; c = b - g * (b - a); fc = sse(c); }
          else { a = c; c = d; fc = fd; d = a + g * (b - a); fd = sse(d); }
        }
        p = 0.5 * (a + b);
        const auto dof = n - (several_speeds ? 3 : 2);
        const double h = 1e-3, curvature = (sse(p + h) - 2.0 * sse(p) + sse(p - h)) / (h * h);
        if (dof > 0 && curvature > 0.0) se = std::sqrt(2.0 * sse(p) / static_cast<double>(dof) / curvature);
      }
      Eigen::VectorXd fitted = fit_speed_law(scaled(p), v2, y, base_beta, several_speeds, n_key, beta_key, out.coefficients);
      out.coefficients.push_back({p_key, p, se, fit_exponent});
      return fitted;
    };
    law_v = fit_with_exponent(rv, fv, base.opener.depth_exponent, base.opener.speed_coefficient_s2_per_m2, "opener.bearing_coefficient",
                              "opener.speed_coefficient_s2_per_m2", "opener.depth_exponent");
    law_h = fit_with_exponent(rh, fh, base.opener.draft_depth_exponent, base.opener.draft_speed_coefficient_s2_per_m2,
                              "opener.draft_coefficient", "opener.draft_speed_coefficient_s2_per_m2", "opener.draft_depth_exponent");
  } else {
    Eigen::MatrixXd a(n, 1);
    a.col(0) = rv;
    const LinearFit f = least_squares(a, fv);
    const double nw = f.beta(0);
    if (!(nw > 0.0)) throw ComputeError(fmt::format("force-law fit: wheel.bearing_coefficient came out {:g}, not > 0", nw));
    out.coefficients.push_back({"wheel.bearing_coefficient", nw, std::sqrt(f.covariance(0, 0)), true});
    law_v = f.fitted;
    // the rolling resistance acts on the law's own vertical force: regressor N_w Z sqrt(z / (2r - z))
    Eigen::MatrixXd b(n, 1);
    b.col(0) = nw * rh;
    const LinearFit g = least_squares(b, fh);
    out.coefficients.push_back({"wheel.rolling_resistance_factor", g.beta(0), std::sqrt(g.covariance(0, 0)), true});
    law_h = g.fitted;
  }
  out.vertical_law_N.assign(law_v.data(), law_v.data() + n);
  out.draft_law_N.assign(law_h.data(), law_h.data() + n);
  out.vertical_rms_N = rms(fv - law_v);
  out.draft_rms_N = rms(fh - law_h);
  out.vertical_r2 = r_squared(fv, law_v);
  out.draft_r2 = r_squared(fh, law_h);
  out.vertical_depth_exponent_residual = depth_exponent_residual(depth, fv, law_v);
  return out;
}

FluctuationFit fit_fluctuation(const std::vector<ToolPoint>& points) {
  std::vector<const ToolPoint*> opener;  // the opener's tests with a positive mean force
  for (const ToolPoint& p : points)
    if (p.part == SoilPart::opener && p.vertical_N > 0.0) opener.push_back(&p);
  if (opener.empty()) return FluctuationFit{};
  FluctuationFit out;
  out.tests = opener.size();
  out.cv_min = std::numeric_limits<double>::infinity();
  out.cv_max = 0.0;
  double sf = 0.0, ff = 0.0;
  for (const ToolPoint* p : opener) {
    sf += p->vertical_sd_N * p->vertical_N;
    ff += p->vertical_N * p->vertical_N;
    out.cv_min = std::min(out.cv_min, p->vertical_sd_N / p->vertical_N);
    out.cv_max = std::max(out.cv_max, p->vertical_sd_N / p->vertical_N);
  }
  out.cv = sf / ff;
  double ss = 0.0;
  for (const ToolPoint* p : opener) {
    const double r = p->vertical_sd_N - out.cv * p->vertical_N;
    ss += r * r;
  }
  out.rms_N = std::sqrt(ss / static_cast<double>(out.tests));
  return out;
}

SoilCard apply_fits(const SoilCard& base, const std::vector<LawFit>& fits) {
  SoilCard c = base;
  for (const LawFit& f : fits)
    for (const FittedCoefficient& k : f.coefficients) {
      if (!k.fitted) continue;
      if (k.key == "opener.bearing_coefficient") c.opener.bearing_coefficient = k.value;
      else if (k.key == "opener.speed_coefficient_s2_per_m2") c.opener.speed_coefficient_s2_per_m2 = k.value;
      else if (k.key == "opener.draft_coefficient") c.opener.draft_coefficient = k.value;
      else if (k.key == "opener.draft_speed_coefficient_s2_per_m2") c.opener.draft_speed_coefficient_s2_per_m2 = k.value;
      else if (k.key == "opener.depth_exponent") c.opener.depth_exponent = k.value;
      else if (k.key == "opener.draft_depth_exponent") c.opener.draft_depth_exponent = k.value;
      else if (k.key == "wheel.bearing_coefficient") c.wheel.bearing_coefficient = k.value;
      else if (k.key == "wheel.rolling_resistance_factor") c.wheel.rolling_resistance_factor = k.value;
      else throw std::logic_error("apply_fits: unknown key " + k.key);
    }
  return c;
}

}  // namespace ntsu::soil_surrogate
