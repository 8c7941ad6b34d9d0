#include "ntsu/errors.hpp"
#include "ntsu/join.hpp"
#include "ntsu/field_data/cards.hpp"

#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

#include "toml_reader.hpp"

namespace ntsu::field_data {

namespace embedded {
extern const char* const units_reference_unit_toml;
extern const char* const soils_loam_ci012_toml;
extern const char* const soils_loam_ci018_toml;
extern const char* const soils_loam_ci025_toml;
extern const char* const calibrated_unit_toml;
extern const char* const calibrated_loam_ci012_toml;
extern const char* const calibrated_loam_ci018_toml;
extern const char* const calibrated_loam_ci025_toml;
extern const char* const reference_doe_design_paper_csv;
extern const char* const reference_doe_levels_csv;
}  // namespace embedded

namespace {

std::string join(const std::string& source, const std::vector<std::string>& problems) {
  return join_problems("invalid card " + source + ":", problems);
}

std::string read_file(const std::filesystem::path& file) { return detail::read_card_file(file, "card file"); }

toml::table parse_toml(std::string_view text, const std::string& source) { return detail::parse_toml_text(text, source); }

void finish(detail::TableReader& r, std::vector<std::string>& problems,
            const std::vector<std::string>& validation, const std::string& source) {
  r.report_unknown();
  // Validation is meaningful only once every key was read as a number.
  if (problems.empty()) {
    for (const auto& v : validation) problems.push_back(r.locate(v));
  }
  if (!problems.empty()) throw CardError(source, problems);
}

}  // namespace

CardError::CardError(const std::string& source, const std::vector<std::string>& problems)
    : InputError(join(source, problems)), problems_(problems) {}

model::UnitParams parse_unit_card(std::string_view text, const std::string& source) {
  const toml::table root = parse_toml(text, source);
  std::vector<std::string> problems;
  detail::TableReader r(root, source, problems);
  model::UnitParams u;
  u.name = r.string("unit", "name");
  u.gravity_m_per_s2 = r.number("unit", "gravity_m_per_s2");

  auto& l = u.linkage;
  l.link_length_m = r.number("linkage", "link_length_m");
  l.links_mass_kg = r.number("linkage", "links_mass_kg");
  l.toolbar_pivot_height_m = r.number("linkage", "toolbar_pivot_height_m");
  l.pivot_damping_N_m_s_per_rad = r.number("linkage", "pivot_damping_N_m_s_per_rad");

  auto& s = u.spring;
  s.stiffness_N_per_m = 1000.0 * r.number("spring", "stiffness_N_per_mm");
  s.bracket_from_toolbar_pivot = {r.number("spring", "bracket_x_m"), r.number("spring", "bracket_y_m")};
  s.link_attachment_from_pivot_m = r.number("spring", "link_attachment_m");
  s.free_length_m = r.number("spring", "free_length_m");

  auto& f = u.frame;
  f.mass_kg = r.number("frame", "mass_kg");
  f.com_from_link_pivot = {r.number("frame", "com_x_m"), r.number("frame", "com_y_m")};
  f.opener_bottom_from_link_pivot = {r.number("frame", "opener_bottom_x_m"),
                                     r.number("frame", "opener_bottom_y_m")};
  f.arm_pivot_from_link_pivot = {r.number("frame", "arm_pivot_x_m"), r.number("frame", "arm_pivot_y_m")};
  f.press_pivot_from_link_pivot = {r.number("frame", "press_pivot_x_m"),
                                   r.number("frame", "press_pivot_y_m")};
  f.opener_disc_radius_m = r.number("frame", "opener_disc_radius_m");
  f.opener_bearing_width_m = r.number("frame", "opener_bearing_width_m");

  auto& a = u.arm;
  a.mass_kg = r.number("arm", "mass_kg");
  a.length_m = r.number("arm", "length_m");
  a.stop_lever_m = r.number("arm", "stop_lever_m");
  a.centroidal_inertia_kg_m2 = r.number("arm", "centroidal_inertia_kg_m2");
  a.lower_stop_travel_deg = r.number("arm", "lower_stop_travel_deg");
  a.pivot_damping_N_m_s_per_rad = r.number("arm", "pivot_damping_N_m_s_per_rad");

  auto& g = u.gauge_wheel;
  g.mass_kg = r.number("gauge_wheel", "mass_kg");
  g.radius_m = r.number("gauge_wheel", "radius_m");
  g.width_m = r.number("gauge_wheel", "width_m");
  g.spin_inertia_kg_m2 = r.number("gauge_wheel", "spin_inertia_kg_m2");
  g.tyre_stiffness_N_per_m = r.number("gauge_wheel", "tyre_stiffness_N_per_m");
  g.lump_spin_inertia = r.boolean("gauge_wheel", "lump_spin_inertia");

  auto& p = u.press_wheel;
  p.enabled = r.boolean("press_wheel", "enabled");
  p.mass_kg = r.number("press_wheel", "mass_kg");
  p.radius_m = r.number("press_wheel", "radius_m");
  p.width_m = r.number("press_wheel", "width_m");
  p.arm_length_m = r.number("press_wheel", "arm_length_m");
  p.spring_reference_angle_deg = r.number("press_wheel", "spring_reference_angle_deg");
  p.spring_stiffness_N_per_m = r.number("press_wheel", "spring_stiffness_N_per_m");
  p.spring_preload_N = r.number("press_wheel", "spring_preload_N");
  p.tyre_stiffness_N_per_m = r.number("press_wheel", "tyre_stiffness_N_per_m");
  p.pivot_damping_N_m_s_per_rad = r.number("press_wheel", "pivot_damping_N_m_s_per_rad");

  auto& h = u.handle;
  h.set_depth_m = 1e-3 * r.number("handle", "set_depth_mm");
  const std::string law = r.string("handle", "contact_law");
  if (auto parsed = model::contact_law_from_name(law)) {
    h.contact.law = *parsed;
  } else if (problems.empty()) {
    problems.push_back(r.locate("handle.contact_law: unknown contact law '" + law +
                                "'; allowed: " + model::contact_law_name_list()));
  }
  h.contact.linear_stiffness_N_per_m = r.number("handle", "linear_stiffness_N_per_m");
  h.contact.linear_damping_N_s_per_m = r.number("handle", "linear_damping_N_s_per_m");
  h.contact.hertz_stiffness_N_per_m1_5 = r.number("handle", "hertz_stiffness_N_per_m1_5");
  h.contact.restitution = r.number("handle", "restitution");
  h.contact.approach_velocity_floor_m_per_s = r.number("handle", "approach_velocity_floor_m_per_s");

  auto& d = u.dem;
  d.opener_included_angle_deg = r.number("dem", "opener_included_angle_deg");
  d.opener_disc_thickness_m = r.number("dem", "opener_disc_thickness_m");
  d.gauge_wheel_lateral_offset_m = r.number("dem", "gauge_wheel_lateral_offset_m");
  d.wheel_material = r.string("dem", "wheel_material");
  d.rolling = r.string("dem", "rolling");
  d.opener_disc_spin_inertia_kg_m2 = r.number("dem", "opener_disc_spin_inertia_kg_m2");
  d.press_wheel_spin_inertia_kg_m2 = r.number("dem", "press_wheel_spin_inertia_kg_m2");

  finish(r, problems, u.validate(), source);
  return u;
}

soil_surrogate::SoilCard parse_soil_card(std::string_view text, const std::string& source) {
  const toml::table root = parse_toml(text, source);
  std::vector<std::string> problems;
  detail::TableReader r(root, source, problems);
  soil_surrogate::SoilCard c;
  c.name = r.string("soil", "name");
  c.status = r.string("soil", "status");
  c.provenance = r.string("soil", "provenance");
  c.nominal_cone_index_Pa = 1e6 * r.number("soil", "nominal_cone_index_MPa");
  std::vector<double> depth = r.numbers("cone_index", "depth_mm");
  std::vector<double> ci = r.numbers("cone_index", "ci_MPa");
  c.heterogeneity.coefficient_of_variation = r.number("heterogeneity", "coefficient_of_variation");
  c.heterogeneity.correlation_length_m = r.number("heterogeneity", "correlation_length_m");
  c.opener.bearing_coefficient = r.number("opener", "bearing_coefficient");
  c.opener.speed_coefficient_s2_per_m2 = r.number("opener", "speed_coefficient_s2_per_m2");
  c.opener.damping_N_s_per_m = r.number("opener", "damping_N_s_per_m");
  c.opener.draft_coefficient = r.number("opener", "draft_coefficient");
  c.opener.draft_speed_coefficient_s2_per_m2 = r.number("opener", "draft_speed_coefficient_s2_per_m2");
  c.opener.depth_exponent = r.number("opener", "depth_exponent");
  c.opener.draft_depth_exponent = r.number("opener", "draft_depth_exponent");
  c.wheel.bearing_coefficient = r.number("wheel", "bearing_coefficient");
  c.wheel.damping_N_s_per_m = r.number("wheel", "damping_N_s_per_m");
  c.wheel.rolling_resistance_factor = r.number("wheel", "rolling_resistance_factor");

  std::vector<std::string> validation;
  if (depth.size() != ci.size() || depth.empty()) {
    validation.push_back("cone_index.ci_MPa: needs one value per depth (" +
                         std::to_string(depth.size()) + " depths, " + std::to_string(ci.size()) +
                         " values)");
  } else {
    for (double& d : depth) d *= 1e-3;
    for (double& v : ci) v *= 1e6;
    c.cone_index = soil_surrogate::ConeIndexProfile(depth, ci);
    validation = c.validate();
  }
  if (!(c.nominal_cone_index_Pa > 0.0 && c.nominal_cone_index_Pa <= 20e6)) {
    validation.push_back("soil.nominal_cone_index_MPa: must be in (0, 20]");
  }
  finish(r, problems, validation, source);
  return c;
}

std::string format_soil_card(const soil_surrogate::SoilCard& c, const std::string& header) {
  const auto num = detail::toml_float;
  auto list = [&](const std::vector<double>& v, double scale) {
    std::string t = "[";
    for (std::size_t i = 0; i < v.size(); ++i) t += (i ? ", " : "") + num(v[i] * scale);
    return t + "]";
  };
  const auto quoted = detail::toml_string;
  std::ostringstream o;
  std::istringstream lines(header);
  for (std::string line; std::getline(lines, line);) o << "# " << line << "\n";
  o << "\n[soil]\nname = " << quoted(c.name) << "\nstatus = " << quoted(c.status)
    << "\nnominal_cone_index_MPa = " << num(c.nominal_cone_index_Pa / 1e6)
    << "\nprovenance = " << quoted(c.provenance) << "\n\n[cone_index]\ndepth_mm = "
    << list(c.cone_index.depths_m(), 1e3) << "\nci_MPa = " << list(c.cone_index.values_Pa(), 1e-6)
    << "\n\n[heterogeneity]\ncoefficient_of_variation = " << num(c.heterogeneity.coefficient_of_variation)
    << "\ncorrelation_length_m = " << num(c.heterogeneity.correlation_length_m)
    << "\n\n[opener]\nbearing_coefficient = " << num(c.opener.bearing_coefficient)
    << "\nspeed_coefficient_s2_per_m2 = " << num(c.opener.speed_coefficient_s2_per_m2)
    << "\ndamping_N_s_per_m = " << num(c.opener.damping_N_s_per_m)
    << "\ndraft_coefficient = " << num(c.opener.draft_coefficient)
    << "\ndraft_speed_coefficient_s2_per_m2 = " << num(c.opener.draft_speed_coefficient_s2_per_m2)
    << "\ndepth_exponent = " << num(c.opener.depth_exponent)
    << "\ndraft_depth_exponent = " << num(c.opener.draft_depth_exponent)
    << "\n\n[wheel]\nbearing_coefficient = " << num(c.wheel.bearing_coefficient)
    << "\ndamping_N_s_per_m = " << num(c.wheel.damping_N_s_per_m)
    << "\nrolling_resistance_factor = " << num(c.wheel.rolling_resistance_factor) << "\n";
  return o.str();
}

std::string set_card_value(std::string_view text, std::string_view key, double value, std::string_view note) {
  const auto dot = key.find('.');
  if (dot == std::string_view::npos) throw InputError("card key '" + std::string(key) + "' needs a section");
  const std::string section = "[" + std::string(key.substr(0, dot)) + "]";
  const std::string name(key.substr(dot + 1));
  std::string out;
  std::istringstream in{std::string(text)};
  bool in_section = false, done = false;
  for (std::string line; std::getline(in, line);) {
    const auto first = line.find_first_not_of(" \t");
    if (first != std::string::npos && line[first] == '[') in_section = line.compare(first, section.size(), section) == 0;
    if (in_section && !done && first != std::string::npos && line.compare(first, name.size(), name) == 0) {
      const auto eq = line.find('=', first + name.size());
      const bool exact = eq != std::string::npos &&
                         line.find_first_not_of(" \t", first + name.size()) == eq;
      if (exact) {
        const auto hash = line.find('#', eq);
        std::ostringstream v;
        v.precision(10);
        v << value;
        std::string num = v.str();
        if (num.find_first_of(".eEn") == std::string::npos) num += ".0";
        std::string rebuilt = line.substr(0, eq + 1) + " " + num;
        if (hash != std::string::npos) {
          rebuilt += std::string(std::max<std::size_t>(1, hash > rebuilt.size() ? hash - rebuilt.size() : 1), ' ') + "#";
          if (!note.empty()) rebuilt += " [" + std::string(note) + "]";
          rebuilt += line.substr(hash + 1);
        } else if (!note.empty()) {
          rebuilt += "  # [" + std::string(note) + "]";
        }
        line = rebuilt;
        done = true;
      }
    }
    out += line + "\n";
  }
  if (!done) throw InputError("card key '" + std::string(key) + "' not found in the card");
  return out;
}

model::UnitParams load_unit_card(const std::filesystem::path& file) {
  return parse_unit_card(read_file(file), file.string());
}

soil_surrogate::SoilCard load_soil_card(const std::filesystem::path& file) {
  return parse_soil_card(read_file(file), file.string());
}

namespace {
constexpr std::size_t index_of(CardSet set) { return set == CardSet::defaults ? 0 : 1; }
}  // namespace

std::string_view builtin_unit_card_file(CardSet set) {
  return set == CardSet::defaults ? "field_data/calibrated/unit.toml" : "field_data/units/reference_unit.toml";
}

std::string_view builtin_unit_card_text(CardSet set) {
  return set == CardSet::defaults ? embedded::calibrated_unit_toml : embedded::units_reference_unit_toml;
}
std::string_view builtin_paper_design_csv() { return embedded::reference_doe_design_paper_csv; }
std::string_view builtin_doe_levels_csv() { return embedded::reference_doe_levels_csv; }

model::UnitParams builtin_unit(CardSet set) {
  // parsed once (thread-safe), copied per call: runs and sweeps ask for it many times
  static const std::array<model::UnitParams, 2> units{
      parse_unit_card(builtin_unit_card_text(CardSet::defaults),
                      std::string(builtin_unit_card_file(CardSet::defaults)) + " (built in)"),
      parse_unit_card(builtin_unit_card_text(CardSet::uncalibrated),
                      std::string(builtin_unit_card_file(CardSet::uncalibrated)) + " (built in)")};
  return units[index_of(set)];
}

const std::vector<BuiltinSoil>& builtin_soils(CardSet set) {
  static const std::array<std::vector<BuiltinSoil>, 2> soils{
      std::vector<BuiltinSoil>{
          {0.12, "field_data/calibrated/loam_ci012.toml", embedded::calibrated_loam_ci012_toml},
          {0.18, "field_data/calibrated/loam_ci018.toml", embedded::calibrated_loam_ci018_toml},
          {0.25, "field_data/calibrated/loam_ci025.toml", embedded::calibrated_loam_ci025_toml}},
      std::vector<BuiltinSoil>{
          {0.12, "field_data/soils/loam_ci012.toml", embedded::soils_loam_ci012_toml},
          {0.18, "field_data/soils/loam_ci018.toml", embedded::soils_loam_ci018_toml},
          {0.25, "field_data/soils/loam_ci025.toml", embedded::soils_loam_ci025_toml}}};
  return soils[index_of(set)];
}

soil_surrogate::SoilCard builtin_soil_for_cone_index(double ci_MPa, CardSet set) {
  // each built-in card parsed once (thread-safe), in builtin_soils() order
  static const std::array<std::vector<soil_surrogate::SoilCard>, 2> parsed = [] {
    std::array<std::vector<soil_surrogate::SoilCard>, 2> cards;
    for (CardSet s : {CardSet::defaults, CardSet::uncalibrated})
      for (const auto& c : builtin_soils(s))
        cards[index_of(s)].push_back(parse_soil_card(c.text, std::string(c.file) + " (built in)"));
    return cards;
  }();
  std::size_t best = 0;
  const auto& soils = builtin_soils(set);
  for (std::size_t i = 1; i < soils.size(); ++i) {
    if (std::abs(soils[i].cone_index_MPa - ci_MPa) < std::abs(soils[best].cone_index_MPa - ci_MPa)) best = i;
  }
  return scaled_to_cone_index(parsed[index_of(set)][best], ci_MPa);
}

soil_surrogate::SoilCard scaled_to_cone_index(soil_surrogate::SoilCard card, double ci_MPa) {
  const double mean = card.cone_index.mean_0_100mm();
  const double target = ci_MPa * 1e6;
  if (std::abs(mean - target) > 1e-9 * target) {
    card.cone_index = card.cone_index.scaled(target / mean);
    card.nominal_cone_index_Pa = target;
    card.name += "_scaled";
    std::ostringstream m;
    m << "; cone-index profile scaled to a 0-100 mm mean of " << ci_MPa << " MPa";
    card.provenance += m.str();
  }
  return card;
}

}  // namespace ntsu::field_data
