#pragma once
/// Factors and designs of experiments (issue 3, "Designs and sweeps").
///
/// A factor is a column of the results table (its name) and the setting it drives (its key):
///   run settings  velocity_m_per_s (m/s), ssc_N_per_mm (N/mm), cone_index_MPa (MPa), seed (integer),
///                 roughness_class (text levels: ISO 8608 class A-H or none),
///                 contact_law (text levels: linear-damped, hunt-crossley, lankarani-nikravesh, flores)
///   unit card     "unit.<section.key>" or "<section.key>" in the card's units, e.g. frame.mass_kg,
///                 handle.set_depth_mm, handle.restitution (spring.stiffness_N_per_mm is the SSC)
///   soil card     "soil.<section.key>" or "<section.key>", e.g. opener.bearing_coefficient
///
/// A design is a list of runs (test number, one level per factor):
///   paper           the study's 19 runs in Table 6 order (field_data/reference/doe_design_paper.csv,
///                   coded on the Table 5 levels of doe_levels.csv, so other 3-level factors can take
///                   the layout); rows carry the file's `source` (published or inferred)
///   box-behnken     every pair of factors at -1/+1 with the others at 0 (4 C(k,2) edge runs, in pair
///                   order (1,2), (1,3), ..., each as (-,-), (+,-), (-,+), (+,+)), then N centre points
///   full-factorial  every combination of the levels, the first factor varying slowest
///   lhs             Latin hypercube: N samples; for each factor the N strata
///                   [low + i (high - low) / N, low + (i + 1) (high - low) / N) hold one sample each;
///                   std::mt19937_64 from the seed, so a seed gives the same design on every platform
///   FILE.csv        the user's runs: one column per factor (its name, or a factor key), an optional
///                   integer `test` column, '#' comment lines (read with field_data::Table: a cell
///                   holding a comma is quoted, every row has as many cells as the header)
/// Coded levels (paper, box-behnken): -1, 0, +1 are a factor's three `levels`, or low, (low+high)/2,
/// high when it has only low/high (or two levels).

#include "ntsu/errors.hpp"
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace ntsu::studies {

/// A factor level: a number, or a text level for roughness_class and contact_law.
using Level = std::variant<double, std::string>;

[[nodiscard]] std::string level_text(const Level& level);  ///< "2.5", "B"

/// What a factor sets.
enum class FactorTarget {
  velocity,        ///< RunSettings::velocity_m_per_s
  ssc,             ///< RunSettings::ssc_N_per_mm (also key spring.stiffness_N_per_mm)
  cone_index,      ///< the soil card: built-in loam of the nearest level, or the given card, scaled
  seed,            ///< RunSettings::seed
  roughness_class, ///< RunSettings::roughness
  contact_law,     ///< RunSettings::contact_law
  unit_parameter,  ///< a numeric unit-card key (field_data::set_unit_parameter)
  soil_parameter,  ///< a numeric soil-card key (field_data::set_soil_parameter)
};

struct Factor {
  std::string name;           ///< results column; [A-Za-z0-9_.-], not a fixed column's name
  std::string key;            ///< as written, e.g. "velocity_m_per_s", "unit.frame.mass_kg"
  FactorTarget target = FactorTarget::velocity;
  std::string parameter_key;  ///< card key "section.key" for unit/soil parameters
  std::vector<Level> levels;  ///< for paper, box-behnken, full-factorial
  std::optional<double> low;  ///< range for lhs (and coded designs without 3 levels)
  std::optional<double> high;

  [[nodiscard]] bool text_levels() const {
    return target == FactorTarget::roughness_class || target == FactorTarget::contact_law;
  }
  /// Every problem, each starting with the field it concerns ("name: ", "key: ", "levels: ",
  /// "low: ", "high: "). A factor made by make_factor() has a valid key.
  [[nodiscard]] std::vector<std::string> validate() const;
};

/// The problem with one level of this factor ("" when valid): type, seed an integer >= 0, text
/// levels among the allowed ones. Range checks are the run's (a bad value fails that run).
[[nodiscard]] std::string check_level(const Factor& factor, const Level& level);

/// A factor with its key resolved; throws DesignError naming the key (and listing the allowed
/// ones) when the key is unknown.
[[nodiscard]] Factor make_factor(std::string name, std::string key, std::vector<Level> levels = {},
                                 std::optional<double> low = std::nullopt,
                                 std::optional<double> high = std::nullopt);

/// Resolves a factor key; nullopt when unknown. Second: the card key for unit/soil parameters.
[[nodiscard]] std::optional<std::pair<FactorTarget, std::string>> resolve_factor_key(
    std::string_view key);
/// The allowed keys, for messages.
[[nodiscard]] const std::string& allowed_factor_keys();

/// Bad factors or design; what() lists every problem, one per line, each naming the file, line
/// and key (or the option). An InputError (exit code 2).
class DesignError : public InputError {
 public:
  explicit DesignError(std::vector<std::string> problems);
  [[nodiscard]] const std::vector<std::string>& problems() const { return problems_; }

 private:
  std::vector<std::string> problems_;
};

/// The study's Table 5 (doe_levels.csv): working_velocity_m_per_s 1.39/1.94/2.5 (key
/// velocity_m_per_s), spring_stiffness_N_per_mm 2/6/10 (ssc_N_per_mm), cone_index_MPa
/// 0.12/0.18/0.25 (cone_index_MPa); low/high the outer levels. Names as in the reference tables.
[[nodiscard]] std::vector<Factor> default_factors();

/// Factors file (TOML), every problem at once ("file:line: factor[i].field: ..."):
///   [[factor]]
///   name = "velocity"            # optional, default: the key
///   key = "velocity_m_per_s"
///   levels = [1.39, 1.94, 2.5]   # and/or
///   low = 1.39                   # low and high together, low < high
///   high = 2.5
[[nodiscard]] std::vector<Factor> parse_factors(std::string_view toml_text, const std::string& source);
[[nodiscard]] std::vector<Factor> load_factors(const std::filesystem::path& file);

struct DesignRow {
  int test = 0;               ///< test number, unique in the design
  std::vector<Level> values;  ///< one per factor, in the design's factor order
  std::string source;         ///< where the row comes from ("Table 6", "inferred (...)", "box-behnken edge", ...)
  std::string note;           ///< e.g. test 11 of the paper design
};

struct Design {
  std::string name;  ///< paper | box-behnken | full-factorial | lhs | the CSV's path
  std::vector<Factor> factors;
  std::vector<DesignRow> rows;
  std::vector<std::string> notes;
  int samples = 0;                   ///< lhs
  int centre_points = 0;             ///< box-behnken
  std::optional<std::uint64_t> seed; ///< lhs
};

/// The built-in design names, in documented order.
[[nodiscard]] const std::vector<std::string>& design_names();

/// The built-in copies of field_data/reference/doe_design_paper.csv and doe_levels.csv (so ntsu
/// runs from any directory; a test checks they equal the files).
[[nodiscard]] std::string_view builtin_paper_design_text();
[[nodiscard]] std::string_view builtin_doe_levels_text();

/// paper: needs exactly 3 factors with coded levels (default_factors() gives the CSV's values).
[[nodiscard]] Design paper_design(const std::vector<Factor>& factors);
/// The same from another copy of the layout (text of doe_design_paper.csv).
[[nodiscard]] Design paper_design(const std::vector<Factor>& factors, std::string_view csv_text,
                                  const std::string& source);
[[nodiscard]] Design box_behnken_design(const std::vector<Factor>& factors, int centre_points);
[[nodiscard]] Design full_factorial_design(const std::vector<Factor>& factors);
[[nodiscard]] Design latin_hypercube_design(const std::vector<Factor>& factors, int samples,
                                            std::uint64_t seed);
/// User runs. Columns name factors of `factors` or are factor keys (a new factor named by the
/// column); with factors_given every factor of `factors` needs a column.
[[nodiscard]] Design csv_design(std::string_view csv_text, const std::string& source,
                                const std::vector<Factor>& factors, bool factors_given);
[[nodiscard]] Design load_csv_design(const std::filesystem::path& file,
                                     const std::vector<Factor>& factors, bool factors_given);

struct DesignSpec {
  std::string design = "paper";  ///< a design name, or a path to a CSV of runs (ends in .csv)
  int samples = 20;              ///< lhs, >= 1
  int centre_points = 3;         ///< box-behnken, >= 0
  std::uint64_t seed = 1;        ///< lhs
};

/// Dispatches on spec.design; throws DesignError (unknown name, bad counts, bad factors).
[[nodiscard]] Design make_design(const DesignSpec& spec, const std::vector<Factor>& factors,
                                 bool factors_given);

}  // namespace ntsu::studies
