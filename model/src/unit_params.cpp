#include "ntsu/errors.hpp"
#include "ntsu/model/unit_params.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

#include <fmt/format.h>
#include <stdexcept>

namespace ntsu::model {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

/// Collects problems as "key: must be ... (got ...)".
class Checker {
 public:
  explicit Checker(std::vector<std::string>& out) : out_(out) {}

  void finite(const char* key, double v) {
    if (!std::isfinite(v)) add(key, "must be a finite number", v);
  }
  void positive(const char* key, double v) {
    if (!std::isfinite(v) || v <= 0.0) add(key, "must be > 0", v);
  }
  void non_negative(const char* key, double v) {
    if (!std::isfinite(v) || v < 0.0) add(key, "must be >= 0", v);
  }
  void in_range(const char* key, double v, double lo, double hi) {
    if (!std::isfinite(v) || v < lo || v > hi) {
      add(key, fmt::format("must be in [{:g}, {:g}]", lo, hi), v);
    }
  }
  void open_range(const char* key, double v, double lo, double hi) {
    if (!std::isfinite(v) || v <= lo || v >= hi) {
      add(key, fmt::format("must be in ({:g}, {:g})", lo, hi), v);
    }
  }

 private:
  void add(const char* key, const std::string& rule, double v) {
    // {:g}: the six significant digits of an ostream, without its cost per message
    out_.push_back(fmt::format("{}: {} (got {:g})", key, rule, v));
  }
  std::vector<std::string>& out_;
};

}  // namespace

std::vector<std::string> UnitParams::validate() const {
  std::vector<std::string> problems;
  Checker c(problems);
  c.in_range("unit.gravity_m_per_s2", gravity_m_per_s2, 0.0, 100.0);

  c.in_range("linkage.link_length_m", linkage.link_length_m, 0.05, 2.0);
  c.positive("linkage.links_mass_kg", linkage.links_mass_kg);
  c.in_range("linkage.toolbar_pivot_height_m", linkage.toolbar_pivot_height_m, 0.1, 3.0);
  c.non_negative("linkage.pivot_damping_N_m_s_per_rad", linkage.pivot_damping_N_m_s_per_rad);

  c.in_range("spring.stiffness_N_per_mm", spring.stiffness_N_per_m / 1000.0, 0.0, 1.0e4);
  c.finite("spring.bracket_x_m", spring.bracket_from_toolbar_pivot.x_m);
  c.finite("spring.bracket_y_m", spring.bracket_from_toolbar_pivot.y_m);
  c.in_range("spring.link_attachment_m", spring.link_attachment_from_pivot_m, 0.0,
             linkage.link_length_m);
  c.in_range("spring.free_length_m", spring.free_length_m, 0.01, 5.0);

  c.positive("frame.mass_kg", frame.mass_kg);
  for (auto [key, p] : {std::pair{"frame.com", frame.com_from_link_pivot},
                        std::pair{"frame.opener_bottom", frame.opener_bottom_from_link_pivot},
                        std::pair{"frame.arm_pivot", frame.arm_pivot_from_link_pivot},
                        std::pair{"frame.press_pivot", frame.press_pivot_from_link_pivot}}) {
    c.in_range((std::string(key) + "_x_m").c_str(), p.x_m, -3.0, 3.0);
    c.in_range((std::string(key) + "_y_m").c_str(), p.y_m, -3.0, 3.0);
  }
  c.in_range("frame.opener_disc_radius_m", frame.opener_disc_radius_m, 0.05, 0.5);
  c.in_range("frame.opener_bearing_width_m", frame.opener_bearing_width_m, 0.001, 0.5);

  c.positive("arm.mass_kg", arm.mass_kg);
  c.in_range("arm.length_m", arm.length_m, 0.02, 2.0);
  c.in_range("arm.stop_lever_m", arm.stop_lever_m, 0.005, 2.0);
  c.non_negative("arm.centroidal_inertia_kg_m2", arm.centroidal_inertia_kg_m2);
  c.open_range("arm.lower_stop_travel_deg", arm.lower_stop_travel_deg, 0.0, 90.0);
  c.non_negative("arm.pivot_damping_N_m_s_per_rad", arm.pivot_damping_N_m_s_per_rad);

  c.positive("gauge_wheel.mass_kg", gauge_wheel.mass_kg);
  c.in_range("gauge_wheel.radius_m", gauge_wheel.radius_m, 0.02, 1.0);
  c.in_range("gauge_wheel.width_m", gauge_wheel.width_m, 0.005, 1.0);
  c.non_negative("gauge_wheel.spin_inertia_kg_m2", gauge_wheel.spin_inertia_kg_m2);
  c.in_range("gauge_wheel.tyre_stiffness_N_per_m", gauge_wheel.tyre_stiffness_N_per_m, 0.0, 1.0e9);

  if (press_wheel.enabled) {
    c.positive("press_wheel.mass_kg", press_wheel.mass_kg);
    c.in_range("press_wheel.radius_m", press_wheel.radius_m, 0.02, 1.0);
    c.in_range("press_wheel.width_m", press_wheel.width_m, 0.005, 1.0);
    c.in_range("press_wheel.arm_length_m", press_wheel.arm_length_m, 0.02, 2.0);
    c.in_range("press_wheel.spring_reference_angle_deg", press_wheel.spring_reference_angle_deg,
               -80.0, 80.0);
    c.in_range("press_wheel.spring_stiffness_N_per_m", press_wheel.spring_stiffness_N_per_m, 1.0,
               1.0e7);
    c.in_range("press_wheel.spring_preload_N", press_wheel.spring_preload_N, 0.0, 1.0e4);
    c.in_range("press_wheel.tyre_stiffness_N_per_m", press_wheel.tyre_stiffness_N_per_m, 0.0,
               1.0e9);
    c.non_negative("press_wheel.pivot_damping_N_m_s_per_rad",
                   press_wheel.pivot_damping_N_m_s_per_rad);
  }

  c.open_range("dem.opener_included_angle_deg", dem.opener_included_angle_deg, 0.0, 30.0 + 1e-12);
  c.in_range("dem.opener_disc_thickness_m", dem.opener_disc_thickness_m, 1e-4, 0.02);
  c.in_range("dem.gauge_wheel_lateral_offset_m", dem.gauge_wheel_lateral_offset_m, 0.25 * gauge_wheel.width_m,
             1.0);
  if (dem.wheel_material != "rubber" && dem.wheel_material != "steel")
    problems.push_back("dem.wheel_material: must be rubber or steel (got '" + dem.wheel_material + "')");
  if (dem.rolling != "prescribed" && dem.rolling != "driven")
    problems.push_back("dem.rolling: must be prescribed or driven (got '" + dem.rolling + "')");
  c.in_range("dem.opener_disc_spin_inertia_kg_m2", dem.opener_disc_spin_inertia_kg_m2, 1e-6, 10.0);
  c.in_range("dem.press_wheel_spin_inertia_kg_m2", dem.press_wheel_spin_inertia_kg_m2, 1e-6, 10.0);

  c.in_range("handle.set_depth_mm", handle.set_depth_m * 1000.0, 0.0, 150.0);
  const ContactParams& k = handle.contact;
  c.in_range("handle.linear_stiffness_N_per_m", k.linear_stiffness_N_per_m, 1.0, 1.0e12);
  c.in_range("handle.linear_damping_N_s_per_m", k.linear_damping_N_s_per_m, 0.0, 1.0e8);
  c.in_range("handle.hertz_stiffness_N_per_m1_5", k.hertz_stiffness_N_per_m1_5, 1.0, 1.0e14);
  c.open_range("handle.restitution", k.restitution, 0.0, 1.0 + 1e-12);
  c.in_range("handle.approach_velocity_floor_m_per_s", k.approach_velocity_floor_m_per_s, 1.0e-6,
             10.0);

  if (problems.empty()) {
    try {
      (void)derive_geometry(*this);
    } catch (const InputError& e) {
      problems.emplace_back(e.what());
    }
  }
  return problems;
}

UnitGeometry derive_geometry(const UnitParams& unit) {
  UnitGeometry g;
  // Arm on the stop: (O_y - L0 sin(theta_s) - r_gw) - opener_bottom_y = d_set.
  const double o_y = unit.frame.arm_pivot_from_link_pivot.y_m;
  const double ob_y = unit.frame.opener_bottom_from_link_pivot.y_m;
  const double L0 = unit.arm.length_m;
  const double r = unit.gauge_wheel.radius_m;
  const double sin_s = (o_y - r - ob_y - unit.handle.set_depth_m) / L0;
  const double limit = std::sin(80.0 * kDeg);
  if (!(std::abs(sin_s) <= limit)) {
    const double lo = o_y - r - ob_y - L0 * limit;
    const double hi = o_y - r - ob_y + L0 * limit;
    std::ostringstream msg;
    msg << "handle.set_depth_mm: the arm geometry cannot reach this set depth; allowed ["
        << 1000.0 * std::max(lo, 0.0) << ", " << 1000.0 * hi << "] mm (got "
        << 1000.0 * unit.handle.set_depth_m << ")";
    throw InputError(msg.str());
  }
  g.stop_angle_rad = std::asin(sin_s);
  g.lower_stop_angle_rad = g.stop_angle_rad + unit.arm.lower_stop_travel_deg * kDeg;

  // Downforce spring length with the links level (phi = 0): bracket B minus attachment S.
  const double bx = unit.spring.bracket_from_toolbar_pivot.x_m;
  const double by = unit.spring.bracket_from_toolbar_pivot.y_m;
  const double a = unit.spring.link_attachment_from_pivot_m;
  g.spring_working_length_m = std::hypot(bx + a, by);
  if (g.spring_working_length_m < 1e-6) {
    throw InputError("spring: bracket and link attachment coincide at working height");
  }

  // Press arm: torque k L^2 (psi_free - psi); equals preload * L at the reference angle.
  const auto& pw = unit.press_wheel;
  const double psi_ref = pw.spring_reference_angle_deg * kDeg;
  g.press_free_angle_rad =
      pw.enabled ? psi_ref + pw.spring_preload_N / (pw.spring_stiffness_N_per_m * pw.arm_length_m)
                 : psi_ref;
  return g;
}

}  // namespace ntsu::model
