// Unit and soil cards: the shipped files, strict loading, every problem at once.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include "ntsu/errors.hpp"
#include "ntsu/field_data/cards.hpp"
#include "ntsu/field_data/parameter_keys.hpp"
#include "ntsu/model/row_unit.hpp"

using namespace ntsu;

namespace {
std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
std::string replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}
}  // namespace

TEST(Cards, ShippedFilesAreTheBuiltInCards) {
  using field_data::CardSet;
  EXPECT_EQ(slurp(NTSU_SOURCE_DIR "/field_data/calibrated/unit.toml"), field_data::builtin_unit_card_text());
  EXPECT_EQ(slurp(NTSU_SOURCE_DIR "/field_data/units/reference_unit.toml"),
            field_data::builtin_unit_card_text(CardSet::uncalibrated));
  for (CardSet set : {CardSet::defaults, CardSet::uncalibrated}) {
    for (const auto& s : field_data::builtin_soils(set)) {
      EXPECT_EQ(slurp(std::string(NTSU_SOURCE_DIR "/") + std::string(s.file)), s.text);
      const auto card = field_data::parse_soil_card(s.text, std::string(s.file));
      EXPECT_NEAR(card.cone_index.mean_0_100mm(), s.cone_index_MPa * 1e6, 1e-6);
      // made by the mini-DEM cone test (scripts/make-dem-cards.sh): a graded profile, not uniform;
      // the defaults are the same cards with the coefficients that ntsu fit found
      EXPECT_EQ(card.status, set == CardSet::defaults ? "calibrated" : "DEM cone test");
      EXPECT_FALSE(card.cone_index.is_uniform());
      EXPECT_LT(card.cone_index.at(0.0), card.cone_index.at(0.05));
      EXPECT_NE(card.provenance.find("calibrate"), std::string::npos);
    }
  }
}

TEST(Cards, TheDefaultsAreTheUncalibratedCardsWithTheFittedValues) {
  // field_data/calibrated/fit.json: the keys ntsu fit found. The built-in defaults carry exactly
  // those values, and otherwise equal the cards the fit started from.
  std::ifstream in(NTSU_SOURCE_DIR "/field_data/calibrated/fit.json");
  ASSERT_TRUE(in.good());
  const auto fit = nlohmann::json::parse(in);
  using field_data::CardSet;
  const model::UnitParams unit = field_data::builtin_unit(), start = field_data::builtin_unit(CardSet::uncalibrated);
  std::set<std::string> fitted;
  for (const auto& p : fit["parameters"]) {
    const std::string key = p["key"];
    const double v = p["value"];
    fitted.insert(key);
    const auto& unit_keys = field_data::unit_parameter_keys();
    if (std::find(unit_keys.begin(), unit_keys.end(), key) != unit_keys.end()) {
      EXPECT_NEAR(field_data::get_unit_parameter(unit, key), v, 1e-9 * std::abs(v)) << key;
      EXPECT_NE(field_data::get_unit_parameter(start, key), field_data::get_unit_parameter(unit, key)) << key;
    } else {
      for (double ci : {0.12, 0.18, 0.25}) {
        EXPECT_NEAR(field_data::get_soil_parameter(field_data::builtin_soil_for_cone_index(ci), key), v, 1e-9 * std::abs(v))
            << key << " at " << ci;
      }
    }
  }
  ASSERT_FALSE(fitted.empty());
  for (const auto& k : field_data::unit_parameter_keys()) {
    if (!fitted.contains(k)) {
      EXPECT_EQ(field_data::get_unit_parameter(unit, k), field_data::get_unit_parameter(start, k)) << k;
    }
  }
  for (double ci : {0.12, 0.18, 0.25}) {
    const auto a = field_data::builtin_soil_for_cone_index(ci), b = field_data::builtin_soil_for_cone_index(ci, CardSet::uncalibrated);
    for (const auto& k : field_data::soil_parameter_keys()) {
      if (!fitted.contains(k)) {
        EXPECT_EQ(field_data::get_soil_parameter(a, k), field_data::get_soil_parameter(b, k)) << k << " at " << ci;
      }
    }
  }
}

TEST(Cards, ReferenceUnitHasTheSection9Defaults) {
  const model::UnitParams u = field_data::load_unit_card(NTSU_SOURCE_DIR "/field_data/units/reference_unit.toml");
  EXPECT_NEAR(model::carried_weight_N(u) - 0.5 * u.linkage.links_mass_kg * u.gravity_m_per_s2, 102 * 9.81, 1e-9);
  EXPECT_DOUBLE_EQ(u.frame.mass_kg, 84.0);
  EXPECT_DOUBLE_EQ(u.gauge_wheel.radius_m, 0.203);
  EXPECT_DOUBLE_EQ(u.handle.set_depth_m, 0.060);
  EXPECT_EQ(u.handle.contact.law, model::ContactLaw::linear_damped);
  EXPECT_DOUBLE_EQ(u.handle.contact.linear_stiffness_N_per_m, 3e5);
  EXPECT_DOUBLE_EQ(u.handle.contact.linear_damping_N_s_per_m, 30.0);
  EXPECT_TRUE(u.validate().empty());
}

TEST(Cards, EveryProblemIsReportedWithFileLineAndKey) {
  std::string text(field_data::builtin_unit_card_text(field_data::CardSet::uncalibrated));
  text = replace(text, "mass_kg = 84.0", "mass_kg = -84.0");
  text = replace(text, "radius_m = 0.203", "radius_m = 0.203\ncolour = \"green\"");
  try {
    (void)field_data::parse_unit_card(text, "my_unit.toml");
    FAIL();
  } catch (const field_data::CardError& e) {
    ASSERT_EQ(e.problems().size(), 1u) << e.what();  // unknown key first; validation after
    EXPECT_NE(e.problems()[0].find("my_unit.toml:"), std::string::npos);
    EXPECT_NE(e.problems()[0].find("gauge_wheel.colour"), std::string::npos);
  }
  text = replace(text, "colour = \"green\"", "");
  text = replace(text, "\nlength_m = 0.25", "\nlength_m = 0.0");
  try {
    (void)field_data::parse_unit_card(text, "my_unit.toml");
    FAIL();
  } catch (const field_data::CardError& e) {
    ASSERT_EQ(e.problems().size(), 2u) << e.what();
    EXPECT_NE(std::string(e.what()).find("frame.mass_kg: must be > 0 (got -84)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("arm.length_m: must be in [0.02, 2]"), std::string::npos) << e.what();
    // the line of each offending key
    auto line_of = [&](const std::string& needle) {
      const auto at = text.find(needle);
      return 1 + std::count(text.begin(), text.begin() + static_cast<long>(at), '\n');
    };
    EXPECT_NE(std::string(e.what()).find("my_unit.toml:" + std::to_string(line_of("mass_kg = -84.0")) + ": frame.mass_kg"),
              std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("my_unit.toml:" + std::to_string(line_of("\nlength_m = 0.0") + 1) + ": arm.length_m"),
              std::string::npos) << e.what();
  }
}

TEST(Cards, ConeIndexBetweenLevelsScalesTheNearestCard) {
  const auto c = field_data::builtin_soil_for_cone_index(0.2);
  EXPECT_NEAR(c.cone_index.mean_0_100mm(), 0.2e6, 1e-6);
  EXPECT_NE(c.provenance.find("scaled"), std::string::npos);
  const auto exact = field_data::builtin_soil_for_cone_index(0.25);
  EXPECT_EQ(exact.name, "loam_ci025");
}

TEST(Cards, SoilCardWrittenAndReadBackExactly) {
  auto card = field_data::builtin_soil_for_cone_index(0.2);  // scaled: non-round numbers
  card.opener.bearing_coefficient = 1.2345678901234567;
  card.provenance = "fit \"quoted\" text";
  const std::string text = field_data::format_soil_card(card, "line one\nline two");
  const auto back = field_data::parse_soil_card(text, "written.toml");
  EXPECT_EQ(back.name, card.name);
  EXPECT_EQ(back.provenance, card.provenance);
  EXPECT_EQ(back.opener.bearing_coefficient, card.opener.bearing_coefficient);
  // MPa and mm in the file: the SI values round-trip to the last few bits
  for (std::size_t i = 0; i < card.cone_index.values_Pa().size(); ++i) {
    EXPECT_NEAR(back.cone_index.values_Pa()[i], card.cone_index.values_Pa()[i], 1e-12 * card.cone_index.values_Pa()[i]);
    EXPECT_NEAR(back.cone_index.depths_m()[i], card.cone_index.depths_m()[i], 1e-15);
  }
  EXPECT_EQ(back.wheel.damping_N_s_per_m, card.wheel.damping_N_s_per_m);
  EXPECT_EQ(text.rfind("# line one", 0), 0u);
}

TEST(Cards, SetCardValueKeepsCommentsAndChangesOnlyThatKey) {
  const std::string text(field_data::builtin_unit_card_text(field_data::CardSet::uncalibrated));
  const std::string changed = field_data::set_card_value(text, "frame.mass_kg", 91.25);
  const auto u = field_data::parse_unit_card(changed, "changed.toml");
  EXPECT_DOUBLE_EQ(u.frame.mass_kg, 91.25);
  EXPECT_DOUBLE_EQ(u.arm.mass_kg, 4.0);  // arm.mass_kg untouched (same key, other section)
  EXPECT_NE(changed.find("# frame incl. opener"), std::string::npos);
  // a note goes in brackets before the line's comment, or makes one
  const std::string noted = field_data::set_card_value(text, "frame.mass_kg", 91.25, "fitted");
  EXPECT_NE(noted.find("mass_kg = 91.25 "), std::string::npos) << noted;
  EXPECT_NE(noted.find("# [fitted] frame incl. opener"), std::string::npos) << noted;
  EXPECT_EQ(field_data::parse_unit_card(noted, "noted.toml").frame.mass_kg, 91.25);
  EXPECT_THROW((void)field_data::set_card_value(text, "frame.colour", 1.0), ntsu::InputError);
}
