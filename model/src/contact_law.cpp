#include "ntsu/model/contact_law.hpp"

#include <algorithm>
#include <cmath>

namespace ntsu::model {

namespace {
/// The one list of the contact laws and their names.
struct NamedLaw {
  ContactLaw law;
  std::string_view name;
};
constexpr NamedLaw kLaws[] = {{ContactLaw::linear_damped, "linear-damped"},
                              {ContactLaw::hunt_crossley, "hunt-crossley"},
                              {ContactLaw::lankarani_nikravesh, "lankarani-nikravesh"},
                              {ContactLaw::flores, "flores"}};
}  // namespace

const std::vector<std::string>& contact_law_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const NamedLaw& l : kLaws) v.emplace_back(l.name);
    return v;
  }();
  return names;
}

const std::string& contact_law_name_list() {
  static const std::string list = [] {
    std::string s;
    for (const NamedLaw& l : kLaws) s += (s.empty() ? "" : ", ") + std::string(l.name);
    return s;
  }();
  return list;
}

std::optional<ContactLaw> contact_law_from_name(std::string_view name) {
  for (const NamedLaw& l : kLaws)
    if (l.name == name) return l.law;
  return std::nullopt;
}

std::string_view contact_law_name(ContactLaw law) {
  for (const NamedLaw& l : kLaws)
    if (l.law == law) return l.name;
  return "unknown";
}

double hertz_stiffness(double youngs_i_Pa, double poisson_i, double youngs_j_Pa, double poisson_j,
                       double effective_radius_m) {
  const double inv_e_star =
      (1.0 - poisson_i * poisson_i) / youngs_i_Pa + (1.0 - poisson_j * poisson_j) / youngs_j_Pa;
  return 4.0 / 3.0 / inv_e_star * std::sqrt(effective_radius_m);
}

double contact_force(const ContactParams& p, double delta_m, double delta_rate_m_per_s,
                     double approach_velocity_m_per_s) {
  if (delta_m <= 0.0) return 0.0;
  if (p.law == ContactLaw::linear_damped) {
    return std::max(0.0, p.linear_stiffness_N_per_m * delta_m +
                             p.linear_damping_N_s_per_m * delta_rate_m_per_s);
  }
  // Hertz-type laws: F = K delta^1.5 (1 + chi/K delta')
  const double e = p.restitution;
  const double v0 = std::max(std::abs(approach_velocity_m_per_s), p.approach_velocity_floor_m_per_s);
  double chi_over_k = 0.0;
  switch (p.law) {
    case ContactLaw::hunt_crossley: chi_over_k = 3.0 * (1.0 - e) / (2.0 * v0); break;
    case ContactLaw::lankarani_nikravesh: chi_over_k = 3.0 * (1.0 - e * e) / (4.0 * v0); break;
    case ContactLaw::flores: chi_over_k = 8.0 * (1.0 - e) / (5.0 * e * v0); break;
    case ContactLaw::linear_damped: break;
  }
  const double elastic = p.hertz_stiffness_N_per_m1_5 * delta_m * std::sqrt(delta_m);
  return std::max(0.0, elastic * (1.0 + chi_over_k * delta_rate_m_per_s));
}

double contact_elastic_energy(const ContactParams& p, double delta_m) {
  if (delta_m <= 0.0) return 0.0;
  if (p.law == ContactLaw::linear_damped) {
    return 0.5 * p.linear_stiffness_N_per_m * delta_m * delta_m;
  }
  return 0.4 * p.hertz_stiffness_N_per_m1_5 * delta_m * delta_m * std::sqrt(delta_m);
}

}  // namespace ntsu::model
