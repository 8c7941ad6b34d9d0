// Factors, designs and parameter keys: the runs each design makes, the factor files and their
// errors, and the card keys a factor can set.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include "ntsu/field_data/cards.hpp"
#include "ntsu/field_data/parameter_keys.hpp"
#include "ntsu/doe/design.hpp"

using namespace ntsu;
using namespace ntsu::studies;

namespace {

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::vector<std::string> split(const std::string& line, char sep = ',') {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, sep)) out.push_back(cell);
  return out;
}

/// Data lines of a CSV (no '#' comments), split at commas; the header first.
std::vector<std::vector<std::string>> csv_lines(const std::string& path) {
  std::vector<std::vector<std::string>> out;
  std::stringstream ss(slurp(path));
  std::string line;
  while (std::getline(ss, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    out.push_back(split(line));
  }
  return out;
}

double num(const Level& l) { return std::get<double>(l); }

/// "section.key" -> value text of every scalar numeric key of a TOML card (line by line: the cards
/// are flat "key = value  # comment" tables).
std::vector<std::pair<std::string, std::string>> numeric_card_keys(const std::string& text) {
  std::vector<std::pair<std::string, std::string>> out;
  std::stringstream ss(text);
  std::string line, section;
  while (std::getline(ss, line)) {
    line = line.substr(0, line.find('#'));
    while (!line.empty() && (line.back() == ' ' || line.back() == '\r')) line.pop_back();
    if (line.empty()) continue;
    if (line.front() == '[') {
      section = line.substr(1, line.find(']') - 1);
      continue;
    }
    const auto eq = line.find('=');
    std::string key = line.substr(0, eq), value = line.substr(eq + 1);
    key.erase(key.find_last_not_of(' ') + 1);
    value.erase(0, value.find_first_not_of(' '));
    if (value.empty() || value[0] == '"' || value[0] == '\'' || value[0] == '[' || value == "true" || value == "false") continue;
    out.emplace_back(section + "." + key, value);
  }
  return out;
}

std::string expect_design_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const DesignError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no DesignError";
  return {};
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Designs

TEST(Design, BoxBehnkenThreeFactorsHasTheTwelveEdgesAndTheCentrePoints) {
  const auto factors = default_factors();
  const Design d = box_behnken_design(factors, 3);
  ASSERT_EQ(d.rows.size(), 15u);
  std::set<std::vector<int>> edges;
  int centres = 0;
  for (const DesignRow& r : d.rows) {
    std::vector<int> code;
    for (std::size_t j = 0; j < 3; ++j) {
      const auto& lv = factors[j].levels;
      const auto it = std::find(lv.begin(), lv.end(), r.values[j]);
      ASSERT_NE(it, lv.end());
      code.push_back(static_cast<int>(it - lv.begin()) - 1);
    }
    const int nonzero = static_cast<int>(std::count_if(code.begin(), code.end(), [](int c) { return c != 0; }));
    if (nonzero == 0) {
      ++centres;
      EXPECT_EQ(r.source, "box-behnken centre");
    } else {
      EXPECT_EQ(nonzero, 2) << "an edge run has exactly two factors off centre";
      EXPECT_EQ(r.source, "box-behnken edge");
      edges.insert(code);
    }
  }
  EXPECT_EQ(centres, 3);
  // Every pair at every sign combination, each once.
  std::set<std::vector<int>> expected;
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b)
      for (int sa : {-1, 1})
        for (int sb : {-1, 1}) {
          std::vector<int> c(3, 0);
          c[static_cast<std::size_t>(a)] = sa;
          c[static_cast<std::size_t>(b)] = sb;
          expected.insert(c);
        }
  EXPECT_EQ(edges, expected);
  for (std::size_t i = 0; i < d.rows.size(); ++i) EXPECT_EQ(d.rows[i].test, static_cast<int>(i + 1));
  EXPECT_EQ(box_behnken_design(factors, 0).rows.size(), 12u);
  EXPECT_EQ(box_behnken_design(factors, 5).rows.size(), 17u);
  // Four factors: 4 C(4,2) = 24 edges; low/high only: the centre is the midpoint.
  auto f4 = factors;
  f4.push_back(make_factor("mass", "frame.mass_kg", {}, 70.0, 90.0));
  const Design d4 = box_behnken_design(f4, 1);
  EXPECT_EQ(d4.rows.size(), 25u);
  EXPECT_DOUBLE_EQ(num(d4.rows.back().values[3]), 80.0);
}

TEST(Design, FullFactorialHasEveryCombinationOnce) {
  const Design d = full_factorial_design(default_factors());
  ASSERT_EQ(d.rows.size(), 27u);
  std::set<std::vector<double>> distinct;
  for (const DesignRow& r : d.rows) distinct.insert({num(r.values[0]), num(r.values[1]), num(r.values[2])});
  EXPECT_EQ(distinct.size(), 27u);
  // First factor slowest, last fastest.
  EXPECT_DOUBLE_EQ(num(d.rows[0].values[2]), 0.12);
  EXPECT_DOUBLE_EQ(num(d.rows[1].values[2]), 0.18);
  EXPECT_DOUBLE_EQ(num(d.rows[8].values[0]), 1.39);
  EXPECT_DOUBLE_EQ(num(d.rows[9].values[0]), 1.94);
  // Text levels and mixed level counts: 2 x 3.
  const Design m = full_factorial_design({make_factor("roughness", "roughness_class", {std::string("A"), std::string("C")}),
                                          make_factor("depth", "handle.set_depth_mm", {40.0, 50.0, 60.0})});
  ASSERT_EQ(m.rows.size(), 6u);
  EXPECT_EQ(std::get<std::string>(m.rows[5].values[0]), "C");
}

TEST(Design, LatinHypercubeHasOneSamplePerStratumAndIsReproducible) {
  const auto factors = default_factors();
  const int n = 13;
  const Design d = latin_hypercube_design(factors, n, 42);
  ASSERT_EQ(d.rows.size(), static_cast<std::size_t>(n));
  for (std::size_t j = 0; j < factors.size(); ++j) {
    const double lo = *factors[j].low, hi = *factors[j].high;
    std::vector<int> count(n, 0);
    for (const DesignRow& r : d.rows) {
      const double v = num(r.values[j]);
      ASSERT_GE(v, lo);
      ASSERT_LT(v, hi);
      ++count[static_cast<std::size_t>(std::floor((v - lo) / (hi - lo) * n))];
    }
    for (int c : count) EXPECT_EQ(c, 1) << factors[j].name;
  }
  const Design again = latin_hypercube_design(factors, n, 42);
  const Design other = latin_hypercube_design(factors, n, 43);
  bool differs = false;
  for (std::size_t i = 0; i < d.rows.size(); ++i) {
    EXPECT_EQ(d.rows[i].values, again.rows[i].values);
    differs = differs || d.rows[i].values != other.rows[i].values;
  }
  EXPECT_TRUE(differs);
  // std::mt19937_64's sequence is fixed by the standard: the first run of seed 42 is pinned, so a
  // seed gives the same design with every compiler and library.
  EXPECT_DOUBLE_EQ(num(d.rows[0].values[0]), 2.3023577790970751);
  EXPECT_DOUBLE_EQ(num(d.rows[0].values[1]), 2.8714145290345137);
  EXPECT_DOUBLE_EQ(num(d.rows[0].values[2]), 0.14823771360586982);
  // Text factors and the seed have no strata.
  EXPECT_NE(expect_design_error([] {
              (void)latin_hypercube_design({make_factor("r", "roughness_class", {std::string("A"), std::string("B")})}, 4, 1);
            }).find("text levels"),
            std::string::npos);
}

TEST(Design, PaperDesignIsTheNineteenRowsOfTheShippedLayout) {
  const std::string file = NTSU_SOURCE_DIR "/field_data/reference/doe_design_paper.csv";
  EXPECT_EQ(slurp(file), builtin_paper_design_text());
  EXPECT_EQ(slurp(NTSU_SOURCE_DIR "/field_data/reference/doe_levels.csv"), builtin_doe_levels_text());
  const auto lines = csv_lines(file);
  ASSERT_EQ(lines.size(), 20u);
  const Design d = paper_design(default_factors());
  ASSERT_EQ(d.rows.size(), 19u);
  for (std::size_t i = 0; i < 19; ++i) {
    const auto& cells = lines[i + 1];
    EXPECT_EQ(d.rows[i].test, std::stoi(cells[0]));
    for (std::size_t j = 0; j < 3; ++j) EXPECT_DOUBLE_EQ(num(d.rows[i].values[j]), std::stod(cells[j + 1])) << i;
    EXPECT_EQ(d.rows[i].source, cells[4]);
  }
  // Default factor names are the reference tables' columns.
  EXPECT_EQ(d.factors[0].name, lines[0][1]);
  EXPECT_EQ(d.factors[1].name, lines[0][2]);
  EXPECT_EQ(d.factors[2].name, lines[0][3]);
  // Test 11: printed with 0.15 MPa in the study, run at 0.12 MPa, and said so.
  EXPECT_DOUBLE_EQ(num(d.rows[10].values[2]), 0.12);
  EXPECT_NE(d.rows[10].note.find("0.15 MPa"), std::string::npos);
  bool noted = false;
  for (const auto& n : d.notes) noted = noted || (n.starts_with("test 11:") && n.find("0.15 MPa") != std::string::npos);
  EXPECT_TRUE(noted);

  // The published rows are the factor columns of the calibration table, same test numbers.
  const auto cal = csv_lines(NTSU_SOURCE_DIR "/field_data/reference/doe_results_calibration.csv");
  ASSERT_EQ(cal.size(), 13u);
  std::set<int> published;
  for (const DesignRow& r : d.rows) {
    if (r.source == "Table 6") published.insert(r.test);
  }
  EXPECT_EQ(published.size(), 12u);
  for (std::size_t i = 1; i < cal.size(); ++i) {
    const int test = std::stoi(cal[i][0]);
    EXPECT_TRUE(published.contains(test)) << test;
    const DesignRow& r = d.rows[static_cast<std::size_t>(test - 1)];
    ASSERT_EQ(r.test, test);
    for (std::size_t j = 0; j < 3; ++j) EXPECT_DOUBLE_EQ(num(r.values[j]), std::stod(cal[i][j + 1])) << test;
  }
}

TEST(Design, DefaultFactorsAreTable5) {
  const auto f = default_factors();
  const auto lv = csv_lines(NTSU_SOURCE_DIR "/field_data/reference/doe_levels.csv");
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0].target, FactorTarget::velocity);
  EXPECT_EQ(f[1].target, FactorTarget::ssc);
  EXPECT_EQ(f[2].target, FactorTarget::cone_index);
  for (std::size_t j = 0; j < 3; ++j) {
    EXPECT_EQ(f[j].name, lv[0][j + 1]);
    for (std::size_t i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(num(f[j].levels[i]), std::stod(lv[i + 1][j + 1]));
    EXPECT_DOUBLE_EQ(*f[j].low, std::stod(lv[1][j + 1]));
    EXPECT_DOUBLE_EQ(*f[j].high, std::stod(lv[3][j + 1]));
  }
}

TEST(Design, CsvDesignTakesFactorNamesAndKeys) {
  const Design d = csv_design(
      "# my runs\ntest,working_velocity_m_per_s,handle.set_depth_mm,roughness_class\n"
      "3,1.5,50,A\n7, 2.0 ,60,C\n",
      "runs.csv", default_factors(), false);
  ASSERT_EQ(d.rows.size(), 2u);
  ASSERT_EQ(d.factors.size(), 3u);
  EXPECT_EQ(d.factors[0].target, FactorTarget::velocity);
  EXPECT_EQ(d.factors[1].target, FactorTarget::unit_parameter);
  EXPECT_EQ(d.factors[1].parameter_key, "handle.set_depth_mm");
  EXPECT_EQ(d.factors[2].target, FactorTarget::roughness_class);
  EXPECT_EQ(d.rows[1].test, 7);
  EXPECT_DOUBLE_EQ(num(d.rows[1].values[0]), 2.0);
  EXPECT_EQ(std::get<std::string>(d.rows[1].values[2]), "C");
  // Without a test column the runs are numbered 1..n.
  EXPECT_EQ(csv_design("velocity_m_per_s\n1.5\n2\n", "r.csv", {}, false).rows[1].test, 2);

  const std::string bad = expect_design_error([] {
    (void)csv_design("test,velocity_m_per_s,frame.mass_kg\n1,fast,84\n2,1.9,84,5\n", "runs.csv", {}, false);
  });
  EXPECT_NE(bad.find("runs.csv:2: column 'velocity_m_per_s' (velocity_m_per_s): must be a number (got 'fast')"),
            std::string::npos) << bad;
  EXPECT_NE(bad.find("runs.csv:3: 4 cells, the header has 3 columns"), std::string::npos) << bad;
  const std::string unknown = expect_design_error([] { (void)csv_design("velocty\n1\n", "runs.csv", {}, false); });
  EXPECT_NE(unknown.find("runs.csv:1: column 'velocty'"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("velocity_m_per_s"), std::string::npos) << unknown;
  const std::string dup = expect_design_error([] { (void)csv_design("test,seed\n1,1\n1,2\n", "r.csv", {}, false); });
  EXPECT_NE(dup.find("test 1 appears twice"), std::string::npos) << dup;
  // With a factors file every factor needs its column.
  const std::string missing = expect_design_error(
      [] { (void)csv_design("working_velocity_m_per_s\n1.5\n", "r.csv", default_factors(), true); });
  EXPECT_NE(missing.find("factor 'cone_index_MPa' has no column"), std::string::npos) << missing;
}

TEST(Design, UnknownDesignNameIsRefused) {
  const std::string m = expect_design_error([] { (void)make_design({"boxbehnken", 20, 3, 1}, default_factors(), false); });
  EXPECT_NE(m.find("design: unknown design 'boxbehnken'"), std::string::npos) << m;
  EXPECT_NE(m.find("paper, box-behnken, full-factorial, lhs"), std::string::npos) << m;
  EXPECT_NE(expect_design_error([] { (void)make_design({"lhs", 0, 3, 1}, default_factors(), false); }).find("samples"),
            std::string::npos);
  EXPECT_NE(expect_design_error([] { (void)make_design({"box-behnken", 20, -1, 1}, default_factors(), false); })
                .find("centre-points"),
            std::string::npos);
  EXPECT_EQ(make_design({"paper", 20, 3, 1}, default_factors(), false).rows.size(), 19u);
}

// ---------------------------------------------------------------------------------------------
// Factors files

TEST(Factors, FileWithLevelsRangesTextLevelsAndCardKeys) {
  const auto f = parse_factors(R"(
[[factor]]
name = "velocity"
key = "velocity_m_per_s"
levels = [1.39, 1.94, 2.5]
low = 1.39
high = 2.5

[[factor]]
key = "unit.frame.mass_kg"
low = 70
high = 100

[[factor]]
name = "bearing"
key = "opener.bearing_coefficient"
levels = [1.8, 2.1, 2.4]

[[factor]]
name = "roughness"
key = "roughness_class"
levels = ["A", "B", "C"]
)",
                               "f.toml");
  ASSERT_EQ(f.size(), 4u);
  EXPECT_EQ(f[1].name, "unit.frame.mass_kg");
  EXPECT_EQ(f[1].target, FactorTarget::unit_parameter);
  EXPECT_EQ(f[1].parameter_key, "frame.mass_kg");
  EXPECT_EQ(f[2].target, FactorTarget::soil_parameter);
  EXPECT_EQ(f[3].target, FactorTarget::roughness_class);
  EXPECT_EQ(box_behnken_design(f, 2).rows.size(), 26u);
  EXPECT_EQ(resolve_factor_key("spring.stiffness_N_per_mm")->first, FactorTarget::ssc);
  EXPECT_EQ(resolve_factor_key("soil.wheel.damping_N_s_per_m")->second, "wheel.damping_N_s_per_m");
}

TEST(Factors, EveryProblemNamesTheFileLineAndKey) {
  const std::string text = R"([[factor]]
name = "velocity"
key = "velocty"
levels = [1.39, 1.94]

[[factor]]
name = "ssc"
key = "ssc_N_per_mm"
low = 10
high = 2

[[factor]]
name = "ci"
key = "cone_index_MPa"
levels = []

[[factor]]
name = "depth"
key = "handle.set_depth_mm"
levels = [40, "deep", 60]

[[factor]]
name = "rough"
key = "roughness_class"
levels = ["B", "Z"]
colour = "red"
)";
  const std::string m = expect_design_error([&] { (void)parse_factors(text, "f.toml"); });
  EXPECT_NE(m.find("f.toml:3: factor[1].key: unknown factor key 'velocty'; allowed: run settings: velocity_m_per_s"),
            std::string::npos) << m;
  EXPECT_NE(m.find("frame.mass_kg"), std::string::npos) << "the allowed list names the card keys\n" << m;
  EXPECT_NE(m.find("opener.bearing_coefficient"), std::string::npos) << m;
  EXPECT_NE(m.find("f.toml:9: factor[2].low: must be < high (got low = 10, high = 2)"), std::string::npos) << m;
  EXPECT_NE(m.find("f.toml:15: factor[3].levels: is empty"), std::string::npos) << m;
  EXPECT_NE(m.find("f.toml:20: factor[4].levels: level 2 must be a number (got 'deep')"), std::string::npos) << m;
  EXPECT_NE(m.find("f.toml:25: factor[5].levels: level 2 must be an ISO 8608 roughness class"), std::string::npos) << m;
  EXPECT_NE(m.find("f.toml:26: factor[5].colour: unknown key"), std::string::npos) << m;

  EXPECT_NE(expect_design_error([] { (void)parse_factors("[[factor]]\nname = \"x\"\n", "g.toml"); })
                .find("g.toml:1: factor[1].key: missing"),
            std::string::npos);
  EXPECT_NE(expect_design_error([] { (void)parse_factors("x = 1\n", "g.toml"); }).find("g.toml:1: x: unknown top-level key"),
            std::string::npos);
  EXPECT_NE(expect_design_error([] { (void)parse_factors("[[factor]\n", "g.toml"); }).find("g.toml:1"), std::string::npos);
  const std::string twice = expect_design_error([] {
    (void)parse_factors("[[factor]]\nkey = \"ssc_N_per_mm\"\nlow = 2\nhigh = 10\n[[factor]]\nname = \"k\"\n"
                        "key = \"spring.stiffness_N_per_mm\"\nlow = 2\nhigh = 10\n",
                        "g.toml");
  });
  EXPECT_NE(twice.find("g.toml:7: factor 'k'.key: sets the same parameter as factor 'ssc_N_per_mm'"), std::string::npos)
      << twice;
  EXPECT_NE(expect_design_error([] {
              (void)parse_factors("[[factor]]\nname = \"seed\"\nkey = \"seed\"\nlevels = [1, 2]\n", "g.toml");
            }).find("g.toml:2: factor[1].name: 'seed' is a fixed column"),
            std::string::npos);
  EXPECT_NE(expect_design_error([] {
              (void)parse_factors("[[factor]]\nkey = \"seed\"\nlevels = [1.5]\n", "g.toml");
            }).find("integer"),
            std::string::npos);
  EXPECT_NE(expect_design_error([] {
              (void)parse_factors("[[factor]]\nkey = \"soil.nominal_cone_index_MPa\"\nlevels = [0.1]\n", "g.toml");
            }).find("only labels the soil card; vary the soil's cone index with key cone_index_MPa"),
            std::string::npos);
  EXPECT_NE(expect_design_error([] { (void)load_factors("/nonexistent/f.toml"); }).find("/nonexistent/f.toml: cannot open"),
            std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Parameter keys

TEST(ParameterKeys, UnitKeysAreTheNumericKeysOfTheShippedCard) {
  const std::string text = slurp(NTSU_SOURCE_DIR "/field_data/units/reference_unit.toml");
  const auto card = numeric_card_keys(text);
  std::vector<std::string> keys;
  for (const auto& [k, v] : card) keys.push_back(k);
  EXPECT_EQ(field_data::unit_parameter_keys(), keys);
  EXPECT_EQ(keys.size(), 52u);  // 47, and the five numeric keys of [dem] (the bodies in the DEM mode)
  // Each reads back as written in the card (card units: N/mm, mm).
  const model::UnitParams u = field_data::builtin_unit(field_data::CardSet::uncalibrated);
  for (const auto& [k, v] : card) EXPECT_NEAR(field_data::get_unit_parameter(u, k), std::stod(v), 1e-12 * std::abs(std::stod(v))) << k;
  EXPECT_DOUBLE_EQ(u.spring.stiffness_N_per_m, 6000.0);
  EXPECT_DOUBLE_EQ(field_data::get_unit_parameter(u, "spring.stiffness_N_per_mm"), 6.0);
  EXPECT_DOUBLE_EQ(field_data::get_unit_parameter(u, "handle.set_depth_mm"), 60.0);
}

TEST(ParameterKeys, EveryUnitKeyRoundTripsAndSetsWhatTheCardSets) {
  const std::string text(field_data::builtin_unit_card_text());
  const model::UnitParams base = field_data::builtin_unit();
  const auto& keys = field_data::unit_parameter_keys();
  for (const auto& [key, value] : numeric_card_keys(text)) {
    // Set through the key...
    const double v = std::stod(value), changed = v == 0.0 ? 1e-3 : v * 1.001;
    model::UnitParams u = base;
    ASSERT_TRUE(field_data::set_unit_parameter(u, key, changed)) << key;
    EXPECT_NEAR(field_data::get_unit_parameter(u, key), changed, 1e-14 * std::abs(changed)) << key;
    // ...equals the card with that value written in it (same field, same unit).
    const std::string section = key.substr(0, key.find('.')), name = key.substr(key.find('.') + 1);
    std::string edited = text;
    const auto sec = edited.find("[" + section + "]");
    const auto at = edited.find("\n" + name + " ", sec);
    ASSERT_NE(at, std::string::npos) << key;
    const auto eq = edited.find('=', at), eol = edited.find_first_of("#\n", eq);
    edited.replace(eq + 1, eol - eq - 1, " " + fmt::format("{:.17g}", changed) + " ");
    const model::UnitParams from_card = field_data::parse_unit_card(edited, "edited.toml");
    for (const auto& k : keys) {
      EXPECT_EQ(field_data::get_unit_parameter(from_card, k), field_data::get_unit_parameter(u, k)) << key << " vs " << k;
    }
  }
  model::UnitParams u = base;
  EXPECT_FALSE(field_data::set_unit_parameter(u, "frame.colour", 1.0));
  EXPECT_FALSE(field_data::set_unit_parameter(u, "unit.name", 1.0));
  EXPECT_TRUE(std::isnan(field_data::get_unit_parameter(u, "frame.colour")));
  ASSERT_TRUE(field_data::set_unit_parameter(u, "handle.set_depth_mm", 45.0));
  EXPECT_DOUBLE_EQ(u.handle.set_depth_m, 0.045);
  ASSERT_TRUE(field_data::set_unit_parameter(u, "spring.stiffness_N_per_mm", 8.0));
  EXPECT_DOUBLE_EQ(u.spring.stiffness_N_per_m, 8000.0);
}

TEST(ParameterKeys, SoilKeysAreTheNumericKeysOfTheShippedCardAndRoundTrip) {
  const std::string text = slurp(NTSU_SOURCE_DIR "/field_data/soils/loam_ci018.toml");
  const auto card = numeric_card_keys(text);
  std::vector<std::string> keys;
  for (const auto& [k, v] : card) keys.push_back(k);
  EXPECT_EQ(field_data::soil_parameter_keys(), keys);
  const soil_surrogate::SoilCard base = field_data::parse_soil_card(text, "loam_ci018.toml");
  for (const auto& [key, value] : card) {
    const double v = std::stod(value), changed = v * 1.001;
    EXPECT_NEAR(field_data::get_soil_parameter(base, key), v, 1e-12 * std::abs(v)) << key;
    soil_surrogate::SoilCard c = base;
    ASSERT_TRUE(field_data::set_soil_parameter(c, key, changed)) << key;
    EXPECT_NEAR(field_data::get_soil_parameter(c, key), changed, 1e-14 * std::abs(changed)) << key;
    std::string edited = text;
    const std::string section = key.substr(0, key.find('.')), name = key.substr(key.find('.') + 1);
    const auto at = edited.find("\n" + name + " ", edited.find("[" + section + "]"));
    const auto eq = edited.find('=', at), eol = edited.find_first_of("#\n", eq);
    edited.replace(eq + 1, eol - eq - 1, " " + fmt::format("{:.17g}", changed) + " ");
    const auto from_card = field_data::parse_soil_card(edited, "edited.toml");
    for (const auto& k : keys) {
      EXPECT_EQ(field_data::get_soil_parameter(from_card, k), field_data::get_soil_parameter(c, k)) << key << " vs " << k;
    }
  }
  EXPECT_TRUE(std::isnan(field_data::get_soil_parameter(base, "opener.colour")));
}
