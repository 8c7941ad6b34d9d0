#include "ntsu/run/resolve.hpp"
#include "ntsu/join.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/cards.hpp"
#include "ntsu/run/outputs.hpp"

namespace ntsu::studies {

std::string cone_index_problem(double ci, const std::string& key) {
  if (std::isfinite(ci) && ci > 0.0 && ci <= 5.0) return {};
  return fmt::format("{}: must be in (0, 5] MPa (got {})", key, ci);
}

void check_cone_index(double ci, const std::string& key) {
  if (auto p = cone_index_problem(ci, key); !p.empty()) throw InputError(p);
}

std::string replicates_problem(int replicates, const RunSettings& s, const std::string& key) {
  if (replicates < 1 || replicates > 1000) return fmt::format("{}: must be in [1, 1000] (got {})", key, replicates);
  if (replicates > 1 && !s.heterogeneity && s.roughness == "none")
    return fmt::format("{}: {} seeds with --roughness none and --heterogeneity false would give {} identical runs (the "
                       "seed draws only those two fields)",
                       key, replicates, replicates);
  return {};
}

soil_surrogate::SoilCard RunBase::soil_for(double ci) const {
  if (!soil_card) return field_data::builtin_soil_for_cone_index(ci, cards);
  return field_data::scaled_to_cone_index(*soil_card, ci);
}

void refuse_options(const SimulateOptions& o, const std::vector<std::pair<std::string, std::string>>& cannot) {
  std::string problems;
  for (const auto& [option, why] : cannot) {
    if (std::find(o.given.begin(), o.given.end(), option) != o.given.end()) {
      problems += (problems.empty() ? "" : "\n") + option + ": not accepted here: " + why;
    }
  }
  if (!problems.empty()) throw InputError(problems);
}

RunBase resolve_run_base(const SimulateOptions& o) {
  if (o.settings.soil_model == "dem" && !o.dem_mode_allowed)
    throw InputError("--soil-model dem: this command runs the surrogate only; the full DEM mode runs in `ntsu "
                     "simulate`, `ntsu doe` and `ntsu bench --dem-mode`");
  if (o.settings.soil_model == "dem") {
    const std::string why = "the DEM mode's soil is its bed (--bed), not a soil card or the surrogate's fields";
    refuse_options(o, {{"--soil", why}, {"--cone-index", why}, {"--roughness", why}, {"--heterogeneity", why}});
  } else {
    std::vector<std::pair<std::string, std::string>> dem_only;
    for (const auto& name : dem_mode_option_names())
      dem_only.emplace_back(name, "an option of the full DEM mode (--soil-model dem)");
    for (const char* name : {"--vtk-every", "--checkpoint-every", "--no-progress"})
      dem_only.emplace_back(name, "an option of the full DEM mode (--soil-model dem)");
    refuse_options(o, dem_only);
  }
  std::vector<std::string> problems;
  if (o.soil_card && o.cone_index_MPa) problems.emplace_back("soil: give either --soil FILE or --cone-index MPA, not both");
  if (o.unit_card && o.unit_card_text) problems.emplace_back("unit: give either a unit card file or its text, not both");
  if ((o.soil_card || o.cone_index_MPa) && o.soil_card_text)
    problems.emplace_back("soil: give either a soil card (file or text) or a cone index, not both");
  if (o.cone_index_MPa) {
    if (auto p = cone_index_problem(*o.cone_index_MPa, "cone-index"); !p.empty()) problems.push_back(p);
  }
  RunBase b;
  b.settings = o.settings;
  b.cards = o.cards;
  if (o.velocity_kmh) {
    if (!(std::isfinite(*o.velocity_kmh) && *o.velocity_kmh >= 0.36 && *o.velocity_kmh <= 36.0)) {
      problems.push_back(fmt::format("velocity-kmh: must be in [0.36, 36] km/h (0.1-10 m/s) (got {})", *o.velocity_kmh));
    } else {
      b.settings.velocity_m_per_s = *o.velocity_kmh / 3.6;
    }
  }
  for (auto& p : b.settings.validate()) problems.push_back(std::move(p));
  auto fail_if_any = [&] {
    if (!problems.empty()) throw InputError(join_lines(problems));
  };
  fail_if_any();  // before the cards: a card's problems are reported with the card's name

  b.unit = o.unit_card        ? field_data::load_unit_card(*o.unit_card)
           : o.unit_card_text ? field_data::parse_unit_card(o.unit_card_text->text, o.unit_card_text->source)
                              : field_data::builtin_unit(o.cards);
  if (o.soil_card || o.soil_card_text) {
    b.soil_card = o.soil_card ? field_data::load_soil_card(*o.soil_card)
                              : field_data::parse_soil_card(o.soil_card_text->text, o.soil_card_text->source);
    b.soil = *b.soil_card;
  } else {
    b.soil = field_data::builtin_soil_for_cone_index(o.cone_index_MPa.value_or(0.18), o.cards);
  }
  const model::UnitParams run_unit = apply_overrides(b.unit, b.settings);
  for (auto& p : run_unit.validate()) problems.push_back(std::move(p));
  for (auto& p : b.soil.validate()) problems.push_back(std::move(p));
  fail_if_any();

  Json j;
  j["unit_card"] = o.unit_card        ? o.unit_card->string()
                   : o.unit_card_text ? o.unit_card_text->source
                                      : "built-in " + std::string(field_data::builtin_unit_card_file(o.cards));
  j["unit_name"] = b.unit.name;
  j["soil_card"] = o.soil_card        ? o.soil_card->string()
                   : o.soil_card_text ? o.soil_card_text->source
                                      : "built-in " + b.soil.name;
  j["soil_name"] = b.soil.name;
  j["soil_status"] = b.soil.status;
  j["cone_index_MPa"] = b.soil.cone_index.mean_0_100mm() / 1e6;
  j["ssc_N_per_mm"] = run_unit.spring.stiffness_N_per_m / 1000.0;
  j["contact_law"] = std::string(model::contact_law_name(run_unit.handle.contact.law));
  j["set_depth_mm"] = run_unit.handle.set_depth_m * 1e3;
  const Json settings = settings_json(b.settings);  // named: items() refers into it
  for (const auto& [k, v] : settings.items()) {
    if (!j.contains(k)) j[k] = v;
  }
  b.json = j;
  return b;
}

}  // namespace ntsu::studies
