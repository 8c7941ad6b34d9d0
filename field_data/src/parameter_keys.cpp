#include "ntsu/field_data/parameter_keys.hpp"

#include <algorithm>
#include <cmath>

namespace ntsu::field_data {
namespace {

/// One numeric card key: where it lives in the parameter struct and the factor from the card's
/// unit to the struct's SI unit (struct value = card_to_si * card value, as cards.cpp reads it).
template <class Card>
struct KeyEntry {
  const char* key;
  double& (*field)(Card&);
  double card_to_si;
};

// The tables below give the numeric keys that designs, fits and set_card_value() address, with
// their setters and getters. The card loaders (cards.cpp) read the same keys on their own; tests
// (test_design ParameterKeys.*) check that these tables list exactly the numeric keys of the shipped
// cards, in the cards' order, and read back what the cards hold.
#define NTSU_UNIT_KEY(key, member, scale) \
  KeyEntry<model::UnitParams> { key, [](model::UnitParams& u) -> double& { return u.member; }, scale }
#define NTSU_SOIL_KEY(key, member, scale)                                                      \
  KeyEntry<soil_surrogate::SoilCard> {                                                         \
    key, [](soil_surrogate::SoilCard& c) -> double& { return c.member; }, scale                \
  }

const std::vector<KeyEntry<model::UnitParams>>& unit_table() {
  static const std::vector<KeyEntry<model::UnitParams>> t{
      NTSU_UNIT_KEY("unit.gravity_m_per_s2", gravity_m_per_s2, 1.0),
      NTSU_UNIT_KEY("linkage.link_length_m", linkage.link_length_m, 1.0),
      NTSU_UNIT_KEY("linkage.links_mass_kg", linkage.links_mass_kg, 1.0),
      NTSU_UNIT_KEY("linkage.toolbar_pivot_height_m", linkage.toolbar_pivot_height_m, 1.0),
      NTSU_UNIT_KEY("linkage.pivot_damping_N_m_s_per_rad", linkage.pivot_damping_N_m_s_per_rad, 1.0),
      NTSU_UNIT_KEY("spring.stiffness_N_per_mm", spring.stiffness_N_per_m, 1000.0),
      NTSU_UNIT_KEY("spring.bracket_x_m", spring.bracket_from_toolbar_pivot.x_m, 1.0),
      NTSU_UNIT_KEY("spring.bracket_y_m", spring.bracket_from_toolbar_pivot.y_m, 1.0),
      NTSU_UNIT_KEY("spring.link_attachment_m", spring.link_attachment_from_pivot_m, 1.0),
      NTSU_UNIT_KEY("spring.free_length_m", spring.free_length_m, 1.0),
      NTSU_UNIT_KEY("frame.mass_kg", frame.mass_kg, 1.0),
      NTSU_UNIT_KEY("frame.com_x_m", frame.com_from_link_pivot.x_m, 1.0),
      NTSU_UNIT_KEY("frame.com_y_m", frame.com_from_link_pivot.y_m, 1.0),
      NTSU_UNIT_KEY("frame.opener_bottom_x_m", frame.opener_bottom_from_link_pivot.x_m, 1.0),
      NTSU_UNIT_KEY("frame.opener_bottom_y_m", frame.opener_bottom_from_link_pivot.y_m, 1.0),
      NTSU_UNIT_KEY("frame.arm_pivot_x_m", frame.arm_pivot_from_link_pivot.x_m, 1.0),
      NTSU_UNIT_KEY("frame.arm_pivot_y_m", frame.arm_pivot_from_link_pivot.y_m, 1.0),
      NTSU_UNIT_KEY("frame.press_pivot_x_m", frame.press_pivot_from_link_pivot.x_m, 1.0),
      NTSU_UNIT_KEY("frame.press_pivot_y_m", frame.press_pivot_from_link_pivot.y_m, 1.0),
      NTSU_UNIT_KEY("frame.opener_disc_radius_m", frame.opener_disc_radius_m, 1.0),
      NTSU_UNIT_KEY("frame.opener_bearing_width_m", frame.opener_bearing_width_m, 1.0),
      NTSU_UNIT_KEY("arm.mass_kg", arm.mass_kg, 1.0),
      NTSU_UNIT_KEY("arm.length_m", arm.length_m, 1.0),
      NTSU_UNIT_KEY("arm.stop_lever_m", arm.stop_lever_m, 1.0),
      NTSU_UNIT_KEY("arm.centroidal_inertia_kg_m2", arm.centroidal_inertia_kg_m2, 1.0),
      NTSU_UNIT_KEY("arm.lower_stop_travel_deg", arm.lower_stop_travel_deg, 1.0),
      NTSU_UNIT_KEY("arm.pivot_damping_N_m_s_per_rad", arm.pivot_damping_N_m_s_per_rad, 1.0),
      NTSU_UNIT_KEY("gauge_wheel.mass_kg", gauge_wheel.mass_kg, 1.0),
      NTSU_UNIT_KEY("gauge_wheel.radius_m", gauge_wheel.radius_m, 1.0),
      NTSU_UNIT_KEY("gauge_wheel.width_m", gauge_wheel.width_m, 1.0),
      NTSU_UNIT_KEY("gauge_wheel.spin_inertia_kg_m2", gauge_wheel.spin_inertia_kg_m2, 1.0),
      NTSU_UNIT_KEY("gauge_wheel.tyre_stiffness_N_per_m", gauge_wheel.tyre_stiffness_N_per_m, 1.0),
      NTSU_UNIT_KEY("press_wheel.mass_kg", press_wheel.mass_kg, 1.0),
      NTSU_UNIT_KEY("press_wheel.radius_m", press_wheel.radius_m, 1.0),
      NTSU_UNIT_KEY("press_wheel.width_m", press_wheel.width_m, 1.0),
      NTSU_UNIT_KEY("press_wheel.arm_length_m", press_wheel.arm_length_m, 1.0),
      NTSU_UNIT_KEY("press_wheel.spring_reference_angle_deg", press_wheel.spring_reference_angle_deg, 1.0),
      NTSU_UNIT_KEY("press_wheel.spring_stiffness_N_per_m", press_wheel.spring_stiffness_N_per_m, 1.0),
      NTSU_UNIT_KEY("press_wheel.spring_preload_N", press_wheel.spring_preload_N, 1.0),
      NTSU_UNIT_KEY("press_wheel.tyre_stiffness_N_per_m", press_wheel.tyre_stiffness_N_per_m, 1.0),
      NTSU_UNIT_KEY("press_wheel.pivot_damping_N_m_s_per_rad", press_wheel.pivot_damping_N_m_s_per_rad, 1.0),
      NTSU_UNIT_KEY("handle.set_depth_mm", handle.set_depth_m, 1e-3),
      NTSU_UNIT_KEY("handle.linear_stiffness_N_per_m", handle.contact.linear_stiffness_N_per_m, 1.0),
      NTSU_UNIT_KEY("handle.linear_damping_N_s_per_m", handle.contact.linear_damping_N_s_per_m, 1.0),
      NTSU_UNIT_KEY("handle.hertz_stiffness_N_per_m1_5", handle.contact.hertz_stiffness_N_per_m1_5, 1.0),
      NTSU_UNIT_KEY("handle.restitution", handle.contact.restitution, 1.0),
      NTSU_UNIT_KEY("handle.approach_velocity_floor_m_per_s",
                    handle.contact.approach_velocity_floor_m_per_s, 1.0),
      NTSU_UNIT_KEY("dem.opener_included_angle_deg", dem.opener_included_angle_deg, 1.0),
      NTSU_UNIT_KEY("dem.opener_disc_thickness_m", dem.opener_disc_thickness_m, 1.0),
      NTSU_UNIT_KEY("dem.gauge_wheel_lateral_offset_m", dem.gauge_wheel_lateral_offset_m, 1.0),
      NTSU_UNIT_KEY("dem.opener_disc_spin_inertia_kg_m2", dem.opener_disc_spin_inertia_kg_m2, 1.0),
      NTSU_UNIT_KEY("dem.press_wheel_spin_inertia_kg_m2", dem.press_wheel_spin_inertia_kg_m2, 1.0),
  };
  return t;
}

const std::vector<KeyEntry<soil_surrogate::SoilCard>>& soil_table() {
  static const std::vector<KeyEntry<soil_surrogate::SoilCard>> t{
      NTSU_SOIL_KEY("soil.nominal_cone_index_MPa", nominal_cone_index_Pa, 1e6),
      NTSU_SOIL_KEY("heterogeneity.coefficient_of_variation", heterogeneity.coefficient_of_variation, 1.0),
      NTSU_SOIL_KEY("heterogeneity.correlation_length_m", heterogeneity.correlation_length_m, 1.0),
      NTSU_SOIL_KEY("opener.bearing_coefficient", opener.bearing_coefficient, 1.0),
      NTSU_SOIL_KEY("opener.speed_coefficient_s2_per_m2", opener.speed_coefficient_s2_per_m2, 1.0),
      NTSU_SOIL_KEY("opener.damping_N_s_per_m", opener.damping_N_s_per_m, 1.0),
      NTSU_SOIL_KEY("opener.draft_coefficient", opener.draft_coefficient, 1.0),
      NTSU_SOIL_KEY("opener.draft_speed_coefficient_s2_per_m2", opener.draft_speed_coefficient_s2_per_m2, 1.0),
      NTSU_SOIL_KEY("opener.depth_exponent", opener.depth_exponent, 1.0),
      NTSU_SOIL_KEY("opener.draft_depth_exponent", opener.draft_depth_exponent, 1.0),
      NTSU_SOIL_KEY("wheel.bearing_coefficient", wheel.bearing_coefficient, 1.0),
      NTSU_SOIL_KEY("wheel.damping_N_s_per_m", wheel.damping_N_s_per_m, 1.0),
      NTSU_SOIL_KEY("wheel.rolling_resistance_factor", wheel.rolling_resistance_factor, 1.0),
  };
  return t;
}

#undef NTSU_UNIT_KEY
#undef NTSU_SOIL_KEY

template <class Card>
std::vector<std::string> keys_of(const std::vector<KeyEntry<Card>>& table) {
  std::vector<std::string> keys;
  keys.reserve(table.size());
  for (const auto& e : table) keys.emplace_back(e.key);
  return keys;
}

template <class Card>
const KeyEntry<Card>* find(const std::vector<KeyEntry<Card>>& table, std::string_view key) {
  const auto it = std::find_if(table.begin(), table.end(), [&](const auto& e) { return key == e.key; });
  return it == table.end() ? nullptr : &*it;
}

template <class Card>
bool set(const std::vector<KeyEntry<Card>>& table, Card& card, std::string_view key, double value) {
  const KeyEntry<Card>* e = find(table, key);
  if (!e) return false;
  e->field(card) = e->card_to_si * value;
  return true;
}

template <class Card>
double get(const std::vector<KeyEntry<Card>>& table, const Card& card, std::string_view key) {
  const KeyEntry<Card>* e = find(table, key);
  if (!e) return NAN;
  // The accessor only reads here; the table holds one accessor per key for both directions.
  return e->field(const_cast<Card&>(card)) / e->card_to_si;
}

}  // namespace

const std::vector<std::string>& unit_parameter_keys() {
  static const std::vector<std::string> keys = keys_of(unit_table());
  return keys;
}

const std::vector<std::string>& soil_parameter_keys() {
  static const std::vector<std::string> keys = keys_of(soil_table());
  return keys;
}

bool set_unit_parameter(model::UnitParams& unit, std::string_view key, double value) {
  return set(unit_table(), unit, key, value);
}

bool set_soil_parameter(soil_surrogate::SoilCard& soil, std::string_view key, double value) {
  return set(soil_table(), soil, key, value);
}

double get_unit_parameter(const model::UnitParams& unit, std::string_view key) {
  return get(unit_table(), unit, key);
}

double get_soil_parameter(const soil_surrogate::SoilCard& soil, std::string_view key) {
  return get(soil_table(), soil, key);
}

}  // namespace ntsu::field_data
