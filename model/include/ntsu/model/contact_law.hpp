#pragma once
/// Arm-handle contact laws (MODEL.md section 3).
///
///   F_c = K delta^n + chi delta^n delta',   F_c >= 0 (no pull)
///
/// delta  penetration (m), delta' its rate (m/s), v0 the approach velocity latched at the onset of
/// the contact episode (m/s, floored at v0_floor because an arm resting on the stop approaches it
/// at almost zero speed).
///   linear-damped        n = 1,   F = K delta + C delta'           (K N/m, C N s/m; Table 4)
///   hunt-crossley        n = 1.5, chi = 3 K (1 - e) / (2 v0)
///   lankarani-nikravesh  n = 1.5, chi = 3 K (1 - e^2) / (4 v0)
///   flores               n = 1.5, chi = 8 K (1 - e) / (5 e v0)
/// For the Hertz-type laws K is in N/m^1.5: given, or 4/3 E* sqrt(R) of the two materials.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ntsu::model {

enum class ContactLaw { linear_damped, hunt_crossley, lankarani_nikravesh, flores };

/// Names accepted by contact_law_from_name, in the order they are documented.
[[nodiscard]] const std::vector<std::string>& contact_law_names();
/// "linear-damped, hunt-crossley, lankarani-nikravesh, flores": for messages and help.
[[nodiscard]] const std::string& contact_law_name_list();
[[nodiscard]] std::optional<ContactLaw> contact_law_from_name(std::string_view name);
[[nodiscard]] std::string_view contact_law_name(ContactLaw law);

struct ContactParams {
  ContactLaw law = ContactLaw::linear_damped;
  double linear_stiffness_N_per_m = 3.0e5;   ///< K of linear-damped (Table 4)
  double linear_damping_N_s_per_m = 30.0;    ///< C of linear-damped (Table 4)
  double hertz_stiffness_N_per_m1_5 = 1.0e10;  ///< K of the Hertz-type laws (steel on steel)
  double restitution = 0.8;                  ///< e (Cr) of the Hertz-type laws
  double approach_velocity_floor_m_per_s = 0.01;  ///< floor of the latched v0
};

/// Hertz stiffness K = 4/3 E* sqrt(R), 1/E* = (1 - nu_i^2)/E_i + (1 - nu_j^2)/E_j.
[[nodiscard]] double hertz_stiffness(double youngs_i_Pa, double poisson_i, double youngs_j_Pa,
                                     double poisson_j, double effective_radius_m);

/// Contact force (N) for penetration delta (m) and rate (m/s); zero when delta <= 0.
/// approach_velocity is the latched v0 (its magnitude is floored here).
[[nodiscard]] double contact_force(const ContactParams& p, double delta_m, double delta_rate_m_per_s,
                                   double approach_velocity_m_per_s);

/// Elastic energy stored at penetration delta (J): integral of the spring part K delta^n.
[[nodiscard]] double contact_elastic_energy(const ContactParams& p, double delta_m);

}  // namespace ntsu::model
