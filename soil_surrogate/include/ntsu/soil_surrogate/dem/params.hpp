#pragma once
/// Parameters of the mini-DEM engine (MODEL.md section 7): materials, interactions, parallel bonds.
///
/// Contact laws, per pair with effective radius R*, mass m*, moduli E*, G* (SI units):
///   normal   F_n = 4/3 E* sqrt(R*) d^1.5 - c_n v_n,        S_n = 2 E* sqrt(R* d)
///            c_n = gamma(e) sqrt(m* S_n)                     (F_n >= 0: the damper never pulls)
///   tangent  F_t = -S_t s - c_t v_t,  S_t = 8 G* sqrt(R* d), c_t = gamma(e) sqrt(m* S_t),
///            |F_t| <= mu F_n (s is the tangential spring, rescaled when sliding)
///   rolling  M_r += -k_r w_rel dt, k_r = 2.25 S_n mu_r^2 R*^2, |M_r| <= mu_r R* F_n  (EPSD2, the default)
///            or M_r = -mu_r R* F_n w_r / |w_r|, w_r the relative rolling velocity (a constant torque:
///            EDEM's standard rolling friction, LIGGGHTS' cdt), chosen by DemParams::rolling_model
/// gamma(e) is the damping ratio for which a Hertzian collision restitutes exactly e (the equation of
/// a Hertz-Tsuji collision is scale free, so gamma depends on e only; it is found numerically).
///
/// Parallel bonds ("Hertz-Mindlin with Bonding"), disc radius R_b, area A = pi R_b^2, J = pi R_b^4 / 2:
///   dF_n = -S_bn A v_n dt   dF_t = -S_bt A v_t dt   dM_n = -S_bt J w_n dt   dM_t = -S_bn J/2 w_t dt
///   broken, for good, when  -F_n/A + 2 |M_t| R_b / J > sigma_c  or  |F_t|/A + |M_n| R_b / J > tau_c

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ntsu::soil_surrogate::dem {

struct Material {
  double density_kg_per_m3 = 1898.0;
  double shear_modulus_Pa = 7.9e5;
  double poisson_ratio = 0.38;
  [[nodiscard]] double youngs_modulus_Pa() const { return 2.0 * shear_modulus_Pa * (1.0 + poisson_ratio); }
};

struct Interaction {
  double restitution = 0.1;
  double static_friction = 0.268;
  double rolling_friction = 0.2;
};

/// The rolling resistance of every contact (soil-soil, soil-steel, bodies).
enum class RollingModel : std::uint8_t {
  epsd2 = 0,            ///< an elastic-plastic spring on the relative rolling, capped at mu_r R* F_n
  constant_torque = 1,  ///< mu_r R* F_n against the relative rolling velocity, no history
};
/// "epsd2" or "constant_torque", as the parameter files spell it.
[[nodiscard]] const char* rolling_model_name(RollingModel m);
/// The rule a parameter file's simulation.rolling_model must follow, for its error messages.
inline constexpr const char* kRollingModelRule = "must be \"epsd2\" or \"constant_torque\"";
/// The model of that name; none for another text.
[[nodiscard]] std::optional<RollingModel> parse_rolling_model(std::string_view name);

struct BondParams {
  double normal_stiffness_per_area_N_per_m3 = 9e5;
  double shear_stiffness_per_area_N_per_m3 = 9e5;
  double critical_normal_stress_Pa = 3e5;
  double critical_shear_stress_Pa = 3e5;
  /// Bond disc radius as a fraction of the smaller physical radius of the pair (the study does not
  /// state it; 1 is the usual choice).
  double disc_radius_factor = 1.0;
  /// All four stiffnesses and strengths multiplied by this (the study's Table 3 scaling; what
  /// `ntsu calibrate` finds).
  double scale = 1.0;
};

/// Everything the engine needs to know about the soil and the steel. The defaults are the study's
/// Table 2 (the shipped field_data/dem/study_calibrated.toml and field_data::study_dem_params hold
/// the study's three sets).
struct DemParams {
  double particle_radius_m = 0.005;          ///< nominal physical radius
  double contact_radius_m = 0.006;           ///< bonds form between pairs within contact radii
  double radius_spread_min_factor = 0.95;
  double radius_spread_max_factor = 1.05;
  Material soil{};
  Material steel{7850.0, 7.78e10, 0.3};
  Interaction soil_soil{0.1, 0.268, 0.2};
  Interaction soil_steel{0.5, 0.5, 0.4};
  BondParams bond{};
  double time_step_s = 5e-5;
  double gravity_m_per_s2 = 9.81;
  /// The last member: checkpoints of state version 4 and before end where it begins.
  RollingModel rolling_model = RollingModel::epsd2;

  /// Every problem as "key: rule (got value)"; keys as in the parameter file. Includes the
  /// time-step checks against rayleigh_time_step_s() and bond_time_step_s().
  [[nodiscard]] std::vector<std::string> validate() const;
  [[nodiscard]] double min_radius_m() const { return particle_radius_m * radius_spread_min_factor; }
  [[nodiscard]] double max_radius_m() const { return particle_radius_m * radius_spread_max_factor; }
};

/// Rayleigh time step of the smallest particle, pi R sqrt(rho/G) / (0.1631 nu + 0.8766) (s).
[[nodiscard]] double rayleigh_time_step_s(const DemParams& p);
/// Period-based step limit of the stiffest bond mode, 2 pi sqrt(m_min / k_eff) / (2 pi) with
/// k_eff = 2.5 S_b A (translation coupled to rotation); infinite without bonds (s).
[[nodiscard]] double bond_time_step_s(const DemParams& p);
/// Largest allowed step as a fraction of the Rayleigh step, and of the bond step.
inline constexpr double kMaxRayleighFraction = 0.4;
inline constexpr double kMaxBondFraction = 0.5;

/// Damping ratio gamma for which a Hertz-Tsuji collision (F = k d^1.5 + gamma sqrt(m k) d^0.25 d',
/// the force never negative) restitutes e, 0 < e <= 1 (gamma = 0 at e = 1).
[[nodiscard]] double hertz_damping_ratio(double restitution);
/// The restitution such a collision gives with damping ratio gamma (integrated in scaled variables).
[[nodiscard]] double hertz_restitution(double damping_ratio);

}  // namespace ntsu::soil_surrogate::dem
