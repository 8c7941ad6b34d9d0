#include "ntsu/errors.hpp"
#include "ntsu/field_data/dem_params.hpp"

#include <fmt/format.h>

#include <cmath>
#include <sstream>

#include "ntsu/field_data/cards.hpp"
#include "ntsu/field_data/reference_data.hpp"
#include "toml_reader.hpp"

namespace ntsu::field_data {
namespace embedded {
extern const char* const dem_bond_scales_toml;
}  // namespace embedded
namespace dem = soil_surrogate::dem;
namespace {

constexpr const char* kSetBondScalesSource = "field_data/dem/bond_scales.toml";
constexpr const char* kSets[] = {"calibrated", "scaled_1", "scaled_2"};

const auto g = detail::toml_float;

/// One "property,unit,value" table of the reference study (checksum and header verified) as a map.
std::map<std::string, double> property_table(const ReferenceManifest& manifest, std::string_view name) {
  const Table t = read_verified_table(manifest, name);
  const std::vector<std::string> property = t.text("property");
  std::vector<double> value;
  try {
    value = t.numeric("value");
  } catch (const TableError& e) {
    throw ReferenceDataError(e.what());
  }
  std::map<std::string, double> out;
  for (std::size_t i = 0; i < t.rows(); ++i) out[property[i]] = value[i];
  return out;
}

}  // namespace

DemParamsFile parse_dem_params(std::string_view text, const std::string& source) {
  const toml::table root = detail::parse_toml_text(text, source);
  std::vector<std::string> problems;
  detail::TableReader r(root, source, problems);
  DemParamsFile f;
  dem::DemParams& p = f.params;
  p.particle_radius_m = 1e-3 * r.number("particles", "radius_mm");
  p.contact_radius_m = 1e-3 * r.number("particles", "contact_radius_mm");
  p.radius_spread_min_factor = r.number("particles", "radius_spread_min_factor");
  p.radius_spread_max_factor = r.number("particles", "radius_spread_max_factor");
  for (auto [section, m] : {std::pair{"soil", &p.soil}, std::pair{"steel", &p.steel}}) {
    m->density_kg_per_m3 = r.number(section, "density_kg_per_m3");
    m->shear_modulus_Pa = r.number(section, "shear_modulus_Pa");
    m->poisson_ratio = r.number(section, "poisson_ratio");
  }
  for (auto [section, c] : {std::pair{"soil_soil", &p.soil_soil}, std::pair{"soil_steel", &p.soil_steel}}) {
    c->restitution = r.number(section, "restitution");
    c->static_friction = r.number(section, "static_friction");
    c->rolling_friction = r.number(section, "rolling_friction");
  }
  p.bond.normal_stiffness_per_area_N_per_m3 = r.number("bond", "normal_stiffness_per_area_N_per_m3");
  p.bond.shear_stiffness_per_area_N_per_m3 = r.number("bond", "shear_stiffness_per_area_N_per_m3");
  p.bond.critical_normal_stress_Pa = r.number("bond", "critical_normal_stress_Pa");
  p.bond.critical_shear_stress_Pa = r.number("bond", "critical_shear_stress_Pa");
  p.bond.disc_radius_factor = r.number("bond", "disc_radius_factor");
  p.bond.scale = r.number("bond", "scale");
  p.time_step_s = r.number("simulation", "time_step_s");
  p.gravity_m_per_s2 = r.number("simulation", "gravity_m_per_s2");
  // optional: the rolling friction's law (EPSD2 when absent)
  if (root.at_path("simulation.rolling_model")) {
    const std::string name = r.string("simulation", "rolling_model");
    if (const auto m = dem::parse_rolling_model(name)) {
      p.rolling_model = *m;
    } else if (root.at_path("simulation.rolling_model").is_string()) {  // (another type is reported already)
      problems.push_back(r.locate(std::string("simulation.rolling_model: ") + dem::kRollingModelRule + " (got \"" + name + "\")"));
    }
  }

  std::vector<std::string> validation = p.validate();
  if (root.contains("test")) {
    const double n = r.number("test", "particles");
    dem::Box box;
    const double lx = 1e-3 * r.number("test", "bin_length_mm"), ly = 1e-3 * r.number("test", "bin_width_mm");
    const double lz = 1e-3 * r.number("test", "bin_height_mm");
    box.x_min_m = -0.5 * lx;
    box.x_max_m = 0.5 * lx;
    box.y_min_m = -0.5 * ly;
    box.y_max_m = 0.5 * ly;
    box.z_min_m = 0.0;
    box.z_max_m = lz;
    if (!(n >= 1.0 && n == std::floor(n) && n < 1e9)) {
      validation.push_back("test.particles: must be a whole number >= 1 (got " + g(n) + ")");
    } else if (validation.empty()) {
      f.particles = static_cast<std::uint64_t>(n);
      f.bin = box;
      dem::ConeTestSetup s;
      s.box = box;
      s.particles = *f.particles;
      for (auto& v : s.validate(p)) {
        if (v.rfind("test.bin", 0) == 0) v = "test.bin_length_mm" + v.substr(8);
        validation.push_back(v);
      }
    }
  }
  r.report_unknown();
  if (problems.empty())
    for (const auto& v : validation) problems.push_back(r.locate(v));
  if (!problems.empty()) throw CardError(source, problems);
  return f;
}

DemParamsFile load_dem_params(const std::filesystem::path& file) {
  return parse_dem_params(detail::read_card_file(file, "parameter file"), file.string());
}

std::string format_dem_params(const dem::DemParams& p, const std::string& header_comment) {
  std::ostringstream o;
  std::istringstream h(header_comment);
  for (std::string line; std::getline(h, line);) o << "# " << line << "\n";
  o << "\n[particles]\nradius_mm = " << g(p.particle_radius_m * 1e3) << "\ncontact_radius_mm = " << g(p.contact_radius_m * 1e3)
    << "\nradius_spread_min_factor = " << g(p.radius_spread_min_factor)
    << "\nradius_spread_max_factor = " << g(p.radius_spread_max_factor) << "\n";
  for (auto [section, m] : {std::pair{"soil", &p.soil}, std::pair{"steel", &p.steel}})
    o << "\n[" << section << "]\ndensity_kg_per_m3 = " << g(m->density_kg_per_m3) << "\nshear_modulus_Pa = "
      << g(m->shear_modulus_Pa) << "\npoisson_ratio = " << g(m->poisson_ratio) << "\n";
  for (auto [section, c] : {std::pair{"soil_soil", &p.soil_soil}, std::pair{"soil_steel", &p.soil_steel}})
    o << "\n[" << section << "]\nrestitution = " << g(c->restitution) << "\nstatic_friction = " << g(c->static_friction)
      << "\nrolling_friction = " << g(c->rolling_friction) << "\n";
  o << "\n[bond]\nnormal_stiffness_per_area_N_per_m3 = " << g(p.bond.normal_stiffness_per_area_N_per_m3)
    << "\nshear_stiffness_per_area_N_per_m3 = " << g(p.bond.shear_stiffness_per_area_N_per_m3)
    << "\ncritical_normal_stress_Pa = " << g(p.bond.critical_normal_stress_Pa)
    << "\ncritical_shear_stress_Pa = " << g(p.bond.critical_shear_stress_Pa)
    << "\ndisc_radius_factor = " << g(p.bond.disc_radius_factor) << "\nscale = " << g(p.bond.scale) << "\n";
  o << "\n[simulation]\ntime_step_s = " << g(p.time_step_s) << "\ngravity_m_per_s2 = " << g(p.gravity_m_per_s2) << "\n";
  if (p.rolling_model != dem::RollingModel::epsd2)  // the default is not written: files as before
    o << "rolling_model = \"" << dem::rolling_model_name(p.rolling_model) << "\"\n";
  return o.str();
}

dem::DemParams study_dem_params(const std::string& set) {
  const auto manifest = load_reference_manifest();
  const auto t2 = property_table(manifest, "dem_soil_params.csv");
  const auto at = [&](const char* key) {
    const auto it = t2.find(key);
    if (it == t2.end()) throw ReferenceDataError(std::string("dem_soil_params.csv: missing property ") + key);
    return it->second;
  };
  dem::DemParams p;
  p.particle_radius_m = 1e-3 * at("particle_physical_radius");
  p.contact_radius_m = 1e-3 * at("particle_contact_radius");
  p.radius_spread_min_factor = at("particle_radius_spread_min_factor");
  p.radius_spread_max_factor = at("particle_radius_spread_max_factor");
  p.soil = {at("soil_density"), at("soil_shear_modulus"), at("soil_poisson_ratio")};
  p.steel = {at("steel_density"), at("steel_shear_modulus"), at("steel_poisson_ratio")};
  p.soil_soil = {at("restitution_soil_soil"), at("static_friction_soil_soil"), at("rolling_friction_soil_soil")};
  p.soil_steel = {at("restitution_soil_steel"), at("static_friction_soil_steel"), at("rolling_friction_soil_steel")};
  p.time_step_s = at("fixed_time_step");
  p.bond.normal_stiffness_per_area_N_per_m3 = at("bond_normal_stiffness_per_area");
  p.bond.shear_stiffness_per_area_N_per_m3 = at("bond_shear_stiffness_per_area");
  p.bond.critical_normal_stress_Pa = at("bond_critical_normal_stress");
  p.bond.critical_shear_stress_Pa = at("bond_critical_shear_stress");
  if (set == "calibrated") return p;
  // Table 3: soil_set, kn, kt, sigma_c, tau_c, note
  const Table t3 = read_verified_table(manifest, "dem_scaled_params.csv");
  const std::vector<std::string> sets = t3.text("soil_set");
  for (std::size_t i = 0; i < t3.rows(); ++i) {
    if (sets[i] != set) continue;
    try {
      p.bond.normal_stiffness_per_area_N_per_m3 = t3.numeric("bond_normal_stiffness_per_area_N_per_m3")[i];
      p.bond.shear_stiffness_per_area_N_per_m3 = t3.numeric("bond_shear_stiffness_per_area_N_per_m3")[i];
      p.bond.critical_normal_stress_Pa = t3.numeric("bond_critical_normal_stress_Pa")[i];
      p.bond.critical_shear_stress_Pa = t3.numeric("bond_critical_shear_stress_Pa")[i];
    } catch (const TableError& e) {
      throw ReferenceDataError(e.what());
    }
    return p;
  }
  throw InputError("unknown parameter set '" + set + "' (allowed: calibrated, scaled_1, scaled_2)");
}

}  // namespace ntsu::field_data

namespace ntsu::field_data {

std::vector<SetBondScale> parse_set_bond_scales(std::string_view text, const std::string& source) {
  const toml::table root = detail::parse_toml_text(text, source);
  std::vector<std::string> problems;
  detail::TableReader r(root, source, problems);
  std::vector<SetBondScale> out;
  std::vector<std::string> ranges;  // reported only when every key was read
  for (const char* set : kSets) {
    SetBondScale s;
    s.set = set;
    s.scale = r.number(set, "scale");
    s.target_MPa = r.number(set, "target_MPa");
    s.level = r.number(set, "level");
    s.target = r.string(set, "target");
    s.report = r.string(set, "report");
    if (!(std::isfinite(s.scale) && s.scale > 0.0 && s.scale <= 100.0))
      ranges.push_back(fmt::format("{}.scale: must be in (0, 100] (got {})", set, s.scale));
    if (!(std::isfinite(s.target_MPa) && s.target_MPa > 0.0 && s.target_MPa <= 10.0))
      ranges.push_back(fmt::format("{}.target_MPa: must be in (0, 10] MPa (got {})", set, s.target_MPa));
    if (!(std::isfinite(s.level) && s.level > 0.0 && s.level <= 10.0))
      ranges.push_back(fmt::format("{}.level: must be in (0, 10] (got {})", set, s.level));
    out.push_back(std::move(s));
  }
  r.report_unknown();
  if (problems.empty())
    for (const auto& p : ranges) problems.push_back(r.locate(p));
  if (!problems.empty()) throw CardError(source, problems);
  return out;
}

SetBondScale set_bond_scale(const std::string& set) {
  static const std::vector<SetBondScale> scales = parse_set_bond_scales(embedded::dem_bond_scales_toml, kSetBondScalesSource);
  for (const auto& s : scales)
    if (s.set == set) return s;
  throw InputError("unknown parameter set '" + set + "' (allowed: calibrated, scaled_1, scaled_2)");
}

dem::DemParams soil_set_params(const std::string& set) {
  dem::DemParams p = study_dem_params(set);
  p.bond.scale = set_bond_scale(set).scale;
  return p;
}

}  // namespace ntsu::field_data
