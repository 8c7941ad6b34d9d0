#include "ntsu/errors.hpp"
#include "ntsu/soil_surrogate/dem/params.hpp"

#include "text.hpp"

#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace ntsu::soil_surrogate::dem {
namespace {

const auto num = detail::message_number;

void require(std::vector<std::string>& out, bool ok, const std::string& key, const std::string& rule,
             double got) {
  if (!ok) out.push_back(key + ": " + rule + " (got " + num(got) + ")");
}

void check_material(std::vector<std::string>& out, const Material& m, const std::string& section) {
  require(out, std::isfinite(m.density_kg_per_m3) && m.density_kg_per_m3 > 0.0,
          section + ".density_kg_per_m3", "must be > 0", m.density_kg_per_m3);
  require(out, std::isfinite(m.shear_modulus_Pa) && m.shear_modulus_Pa > 0.0,
          section + ".shear_modulus_Pa", "must be > 0", m.shear_modulus_Pa);
  require(out, m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5, section + ".poisson_ratio",
          "must lie in (-1, 0.5)", m.poisson_ratio);
}

void check_interaction(std::vector<std::string>& out, const Interaction& c, const std::string& section) {
  require(out, c.restitution > 0.0 && c.restitution <= 1.0, section + ".restitution",
          "must lie in (0, 1]", c.restitution);
  require(out, std::isfinite(c.static_friction) && c.static_friction >= 0.0,
          section + ".static_friction", "must be >= 0", c.static_friction);
  require(out, std::isfinite(c.rolling_friction) && c.rolling_friction >= 0.0,
          section + ".rolling_friction", "must be >= 0", c.rolling_friction);
}

/// Overlap rate of the scaled Hertz-Tsuji collision x'' = -max(0, x^1.5 + c x^0.25 x').
double accel(double x, double v, double c) {
  if (x <= 0.0) return 0.0;
  const double f = x * std::sqrt(x) + c * std::sqrt(std::sqrt(x)) * v;
  return f > 0.0 ? -f : 0.0;
}

}  // namespace

const char* rolling_model_name(RollingModel m) {
  return m == RollingModel::constant_torque ? "constant_torque" : "epsd2";
}

std::optional<RollingModel> parse_rolling_model(std::string_view name) {
  if (name == "epsd2") return RollingModel::epsd2;
  if (name == "constant_torque") return RollingModel::constant_torque;
  return std::nullopt;
}

std::vector<std::string> DemParams::validate() const {
  std::vector<std::string> out;
  require(out, std::isfinite(particle_radius_m) && particle_radius_m > 0.0, "particles.radius_mm",
          "must be > 0", particle_radius_m * 1e3);
  require(out, std::isfinite(contact_radius_m) && contact_radius_m >= particle_radius_m,
          "particles.contact_radius_mm", "must be >= particles.radius_mm", contact_radius_m * 1e3);
  require(out, radius_spread_min_factor > 0.0 && radius_spread_min_factor <= 1.0,
          "particles.radius_spread_min_factor", "must lie in (0, 1]", radius_spread_min_factor);
  require(out, radius_spread_max_factor >= 1.0 && radius_spread_max_factor <= 2.0,
          "particles.radius_spread_max_factor", "must lie in [1, 2]", radius_spread_max_factor);
  check_material(out, soil, "soil");
  check_material(out, steel, "steel");
  check_interaction(out, soil_soil, "soil_soil");
  check_interaction(out, soil_steel, "soil_steel");
  const auto positive_or_zero = [&](double v, const std::string& key) {
    require(out, std::isfinite(v) && v >= 0.0, key, "must be >= 0", v);
  };
  positive_or_zero(bond.normal_stiffness_per_area_N_per_m3, "bond.normal_stiffness_per_area_N_per_m3");
  positive_or_zero(bond.shear_stiffness_per_area_N_per_m3, "bond.shear_stiffness_per_area_N_per_m3");
  positive_or_zero(bond.critical_normal_stress_Pa, "bond.critical_normal_stress_Pa");
  positive_or_zero(bond.critical_shear_stress_Pa, "bond.critical_shear_stress_Pa");
  require(out, bond.disc_radius_factor > 0.0 && bond.disc_radius_factor <= 2.0,
          "bond.disc_radius_factor", "must lie in (0, 2]", bond.disc_radius_factor);
  require(out, std::isfinite(bond.scale) && bond.scale > 0.0, "bond.scale", "must be > 0", bond.scale);
  require(out, std::isfinite(gravity_m_per_s2) && gravity_m_per_s2 >= 0.0,
          "simulation.gravity_m_per_s2", "must be >= 0", gravity_m_per_s2);
  if (rolling_model != RollingModel::epsd2 && rolling_model != RollingModel::constant_torque)
    out.push_back(std::string("simulation.rolling_model: ") + kRollingModelRule);
  require(out, std::isfinite(time_step_s) && time_step_s > 0.0, "simulation.time_step_s",
          "must be > 0", time_step_s);
  if (!out.empty()) return out;  // the step limits need valid materials

  const double rayleigh = rayleigh_time_step_s(*this);
  require(out, time_step_s <= kMaxRayleighFraction * rayleigh, "simulation.time_step_s",
          "unstable: must be <= " + num(kMaxRayleighFraction) + " x the Rayleigh time step " +
              num(rayleigh) + " s = " + num(kMaxRayleighFraction * rayleigh) + " s",
          time_step_s);
  const double bond_dt = bond_time_step_s(*this);
  if (std::isfinite(bond_dt))
    require(out, time_step_s <= kMaxBondFraction * bond_dt, "simulation.time_step_s",
            "unstable with these bonds: must be <= " + num(kMaxBondFraction) +
                " x the bond step sqrt(m_min / (2.5 S_b A)) = " + num(kMaxBondFraction * bond_dt) +
                " s (lower bond.scale or the bond stiffness)",
            time_step_s);
  return out;
}

double rayleigh_time_step_s(const DemParams& p) {
  const double r = p.min_radius_m();
  const double nu = p.soil.poisson_ratio;
  return std::numbers::pi * r * std::sqrt(p.soil.density_kg_per_m3 / p.soil.shear_modulus_Pa) /
         (0.1631 * nu + 0.8766);
}

double bond_time_step_s(const DemParams& p) {
  const double s = p.bond.scale *
                   std::max(p.bond.normal_stiffness_per_area_N_per_m3, p.bond.shear_stiffness_per_area_N_per_m3);
  if (s <= 0.0) return std::numeric_limits<double>::infinity();
  const double r = p.min_radius_m();
  const double rb = p.bond.disc_radius_factor * r;
  const double area = std::numbers::pi * rb * rb;
  const double m = p.soil.density_kg_per_m3 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  return std::sqrt(m / (2.5 * s * area));
}

double hertz_restitution(double damping_ratio) {
  // Scaled overlap x (impact speed 1): x'' = -max(0, x^1.5 + gamma sqrt(1.5) x^0.25 x'),
  // integrated by RK4 until the overlap closes; the restitution is the exit speed.
  const double c = damping_ratio * std::sqrt(1.5);
  double x = 0.0, v = 1.0;
  const double h = 2e-4;
  for (int n = 0; n < 1000000; ++n) {
    const double k1x = v, k1v = accel(x, v, c);
    const double k2x = v + 0.5 * h * k1v, k2v = accel(x + 0.5 * h * k1x, v + 0.5 * h * k1v, c);
    const double k3x = v + 0.5 * h * k2v, k3v = accel(x + 0.5 * h * k2x, v + 0.5 * h * k2v, c);
    const double k4x = v + h * k3v, k4v = accel(x + h * k3x, v + h * k3v, c);
    const double xn = x + h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double vn = v + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (n > 0 && xn <= 0.0) {
      // the last stretch is free flight or nearly so: interpolate the speed at x = 0
      const double s = x / (x - xn);
      return -(v + s * (vn - v));
    }
    if (vn <= 0.0 && xn > 0.0 && accel(xn, vn, c) == 0.0 && vn > -1e-9) return 0.0;  // stuck at rest
    x = xn;
    v = vn;
  }
  return 0.0;
}

namespace {

double solve_hertz_damping_ratio(double restitution) {
  double lo = 0.0, hi = 1.0;
  while (hertz_restitution(hi) > restitution) hi *= 2.0;
  for (int it = 0; it < 60 && hi - lo > 1e-12 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (hertz_restitution(mid) > restitution ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

double hertz_damping_ratio(double restitution) {
  if (!(restitution > 0.0 && restitution <= 1.0))
    throw InputError("restitution must lie in (0, 1]");
  if (restitution >= 1.0) return 0.0;
  // A pure function that costs about 40 ms (60 bisections over an RK4 collision), asked for by
  // every Engine and body: each restitution is solved once per process.
  static std::mutex mutex;
  static std::map<double, double> solved;
  {
    const std::lock_guard<std::mutex> lock(mutex);
    if (const auto it = solved.find(restitution); it != solved.end()) return it->second;
  }
  const double ratio = solve_hertz_damping_ratio(restitution);
  const std::lock_guard<std::mutex> lock(mutex);
  if (solved.size() >= 256) solved.clear();  // a process uses a few; a fuzzer would grow it without end
  solved.emplace(restitution, ratio);
  return ratio;
}

}  // namespace ntsu::soil_surrogate::dem
