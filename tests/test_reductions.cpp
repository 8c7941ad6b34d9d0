// Analytic limits of the row-unit equations (MODEL.md section 2):
//  - arm locked on the stop: the linkage is a one-degree-of-freedom oscillator whose natural
//    frequency follows from hand-derived M_eff and K_eff;
//  - linkage locked: the arm obeys the study's single-DOF depth-limiting equation
//    J theta'' = M_O(F_g, F_r, F_c, gravity), integrated here independently by RK4.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>

#include "test_support.hpp"

using namespace ntsu;

namespace {

/// Small-oscillation period from the upward zero crossings of x(t) - x_eq (linear interpolation).
double measured_period(const test::Trajectory& tr, std::size_t coord, double x_eq) {
  std::vector<double> crossings;
  for (std::size_t i = 1; i < tr.t.size(); ++i) {
    const double a = tr.y[i - 1][coord] - x_eq, b = tr.y[i][coord] - x_eq;
    if (a < 0.0 && b >= 0.0) crossings.push_back(tr.t[i - 1] + (tr.t[i] - tr.t[i - 1]) * (-a) / (b - a));
  }
  if (crossings.size() < 3) return NAN;
  return (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
}

}  // namespace

TEST(Reductions, ArmLockedLinkageIsOneDofOscillator) {
  model::UnitParams p = test::bare_unit();
  p.spring.stiffness_N_per_m = 100e3;  // stiff enough to hold the unit up without soil
  // a compression spring holds the unit up when its bracket is below the link: a unit that sinks
  // shortens it; free long enough that it stays compressed
  p.spring.bracket_from_toolbar_pivot.y_m = -0.25;
  p.spring.free_length_m = 0.265;
  model::ModelSwitches sw = test::conservative();
  sw.locked[model::kArm] = true;
  const model::RowUnit u(p, sw, 1.94);

  // Hand-derived 1-DOF model: V(phi) = -W L sin(phi) - (m_l g L/2) sin(phi) + k/2 (l_0 - l)^2,
  // l(phi) = |B - S|, S = a (-cos phi, -sin phi), B = (bx, by); T = M_eff phi'^2 / 2.
  const double g = p.gravity_m_per_s2, L = p.linkage.link_length_m, k = p.spring.stiffness_N_per_m;
  const double a = p.spring.link_attachment_from_pivot_m;
  const double bx = p.spring.bracket_from_toolbar_pivot.x_m, by = p.spring.bracket_from_toolbar_pivot.y_m;
  const double m_group = p.frame.mass_kg + p.arm.mass_kg + p.gauge_wheel.mass_kg;
  const double M_eff = m_group * L * L + p.linkage.links_mass_kg * L * L / 3.0;
  const double l0 = p.spring.free_length_m;
  auto V = [&](double phi) {
    const double l = std::hypot(bx + a * std::cos(phi), by + a * std::sin(phi));
    return -(m_group * L + p.linkage.links_mass_kg * L / 2) * g * std::sin(phi) +
           0.5 * k * (l0 - l) * (l0 - l);
  };
  auto dV = [&](double phi) { const double h = 1e-6; return (V(phi + h) - V(phi - h)) / (2 * h); };
  double phi_eq = 0.0;  // Newton on V'(phi) = 0
  for (int i = 0; i < 50; ++i) {
    const double h = 1e-5;
    phi_eq -= dV(phi_eq) / ((dV(phi_eq + h) - dV(phi_eq - h)) / (2 * h));
  }
  const double h = 1e-4;
  const double K_eff = (V(phi_eq + h) - 2 * V(phi_eq) + V(phi_eq - h)) / (h * h);
  const double f_analytic = std::sqrt(K_eff / M_eff) / (2 * std::numbers::pi);

  const model::NoSoil soil;
  std::array<double, model::kStateSize> y0{phi_eq + 0.002, u.geometry.stop_angle_rad, 0, 0, 0, 0};
  const test::Trajectory tr = test::integrate(u, soil, y0, 3.0, 2e-4);
  for (const auto& y : tr.y) ASSERT_DOUBLE_EQ(y[model::kArm], u.geometry.stop_angle_rad);
  const double f_measured = 1.0 / measured_period(tr, model::kLink, phi_eq);
  EXPECT_NEAR(f_measured, f_analytic, 0.005 * f_analytic)
      << "analytic " << f_analytic << " Hz, measured " << f_measured << " Hz";
  EXPECT_GT(f_analytic, 1.0);
}

namespace {

/// A flat soil of known linear law under the gauge wheel: F_v = k z + c z', F_h = mu F_v.
class LinearTestSoil final : public model::SoilEnvironment {
 public:
  double surface = 0.0, k = 2e5, c = 500.0, mu = 0.1;
  model::SoilBodyGeometry gauge_wheels{};  ///< the unit's, for the wheel's penetration
  double surface_height_m(double) const override { return surface; }
  double surface_slope(double) const override { return 0.0; }
  double highest_surface_m() const override { return surface; }
  model::BodyLoads loads(double, const model::BodyStates& states) const override {
    constexpr auto gw = static_cast<std::size_t>(model::SoilBody::gauge_wheels);
    const model::Penetration p = model::penetration(*this, states[gw], gauge_wheels);
    model::BodyLoads out{};
    if (p.depth_m <= 0.0) return out;
    const double fv = std::max(0.0, k * p.depth_m + c * p.depth_rate_m_per_s);
    out[gw] = {-mu * fv, fv, 0.0};
    return out;
  }
};

}  // namespace

TEST(Reductions, LinkageLockedArmFollowsTheStudySingleDofEquation) {
  model::UnitParams p = test::bare_unit();
  model::ModelSwitches sw;  // soil, contact and damping on
  sw.locked[model::kLink] = true;
  const model::RowUnit u(p, sw, 1.94);
  LinearTestSoil soil;
  soil.gauge_wheels = u.soil_bodies[static_cast<std::size_t>(model::SoilBody::gauge_wheels)];

  const double phi = 0.02;  // linkage held here
  const double g = p.gravity_m_per_s2, L = p.linkage.link_length_m, L0 = p.arm.length_m;
  const double L1 = p.arm.stop_lever_m, r = p.gauge_wheel.radius_m;
  const double J = p.gauge_wheel.spin_inertia_kg_m2 + p.gauge_wheel.mass_kg * L0 * L0 +
                   p.arm.centroidal_inertia_kg_m2 + p.arm.mass_kg * L0 * L0 / 4.0;
  // Soil surface so that the wheel sinks 5 mm with the arm 0.1 rad below the handle stop.
  const double O_y = p.linkage.toolbar_pivot_height_m - L * std::sin(phi) + p.frame.arm_pivot_from_link_pivot.y_m;
  const double theta_s = u.geometry.stop_angle_rad, theta_low = u.geometry.lower_stop_angle_rad;
  soil.surface = O_y - L0 * std::sin(theta_s + 0.1) - r + 0.005;
  const auto& cp = p.handle.contact;

  // The study's equation: J theta'' = M_O, moments about O of gravity, the GW soil reaction
  // (vertical F_g at the wheel bottom, lever L0 cos theta; horizontal F_r, lever L0 sin theta),
  // the handle contact F_c (lever L1) and the pivot damping.
  auto moment = [&](double th, double om) {
    const double y_b = O_y - L0 * std::sin(th) - r;
    const double z = soil.surface - y_b, zd = L0 * std::cos(th) * om;
    const double Fg = z > 0 ? std::max(0.0, soil.k * z + soil.c * zd) : 0.0;
    const double Fr = soil.mu * Fg;
    const double dh = L1 * (theta_s - th), dl = L1 * (th - theta_low);
    const double Fc = dh > 0 ? std::max(0.0, cp.linear_stiffness_N_per_m * dh - cp.linear_damping_N_s_per_m * L1 * om) : 0.0;
    const double Fl = dl > 0 ? std::max(0.0, cp.linear_stiffness_N_per_m * dl + cp.linear_damping_N_s_per_m * L1 * om) : 0.0;
    return (p.arm.mass_kg * L0 / 2 + p.gauge_wheel.mass_kg * L0) * g * std::cos(th) -
           Fg * L0 * std::cos(th) - Fr * L0 * std::sin(th) + (Fc - Fl) * L1 -
           p.arm.pivot_damping_N_m_s_per_rad * om;
  };
  // Arm released just above the soil with an upward swing that drives it onto the handle stop.
  double th = theta_s + 0.25, om = -6.0;
  std::array<double, model::kStateSize> y0{phi, th, 0, 0, om, 0};
  const double T = 0.6, dt_out = 1e-3, dt = 1e-6;
  const test::Trajectory tr = test::integrate(u, soil, y0, T, dt_out, "cvode", 1e-11);

  bool hit_stop = false;
  double worst = 0.0;
  std::size_t k = 1;
  for (long n = 1; n <= static_cast<long>(std::llround(T / dt)); ++n) {  // RK4
    const double k1t = om, k1o = moment(th, om) / J;
    const double k2t = om + 0.5 * dt * k1o, k2o = moment(th + 0.5 * dt * k1t, k2t) / J;
    const double k3t = om + 0.5 * dt * k2o, k3o = moment(th + 0.5 * dt * k2t, k3t) / J;
    const double k4t = om + dt * k3o, k4o = moment(th + dt * k3t, k4t) / J;
    th += dt / 6 * (k1t + 2 * k2t + 2 * k3t + k4t);
    om += dt / 6 * (k1o + 2 * k2o + 2 * k3o + k4o);
    hit_stop = hit_stop || th < theta_s;
    if (k < tr.t.size() && std::abs(static_cast<double>(n) * dt - tr.t[k]) < 0.5 * dt) {
      ASSERT_DOUBLE_EQ(tr.y[k][model::kLink], phi);
      worst = std::max(worst, std::abs(tr.y[k][model::kArm] - th));
      ++k;
    }
  }
  EXPECT_TRUE(hit_stop);
  EXPECT_EQ(k, tr.t.size());
  EXPECT_LT(worst, 1e-5) << "largest arm-angle difference (rad)";
}
