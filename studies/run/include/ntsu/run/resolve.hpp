#pragma once
/// The one input resolver: from the run options of a command (cards, run settings, the field's
/// units) to validated run inputs. simulate, bench, doe, fit and optimize all resolve through it, so
/// an option means the same thing and is checked the same way everywhere, before any run starts
/// and before anything is written. An option that a command cannot honour is refused, not ignored.

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "ntsu/field_data/cards.hpp"
#include "ntsu/run/dem_options.hpp"
#include "ntsu/run/run.hpp"

namespace ntsu::studies {

using Json = nlohmann::ordered_json;

/// The run options every run command shares (ntsu simulate's options).
struct SimulateOptions {
  std::optional<std::filesystem::path> unit_card;  ///< default: the built-in unit of `cards`
  std::optional<std::filesystem::path> soil_card;  ///< exclusive with cone_index_MPa
  std::optional<double> cone_index_MPa;            ///< built-in card of the nearest level, scaled
  /// A card given as TOML text rather than a file (the Python module's dicts): the source name
  /// its messages use, and the text. Exclusive with unit_card / soil_card (and cone_index_MPa).
  struct CardText {
    std::string source;
    std::string text;
  };
  std::optional<CardText> unit_card_text, soil_card_text;
  /// The built-in cards used where no card is given: the defaults (calibrated), or the
  /// uncalibrated cards that `ntsu fit` and `ntsu calibrate --forces` start from.
  field_data::CardSet cards = field_data::CardSet::defaults;
  /// Runs of the same settings on seeds seed, seed + 1, ..., seed + R - 1 (the random fields'
  /// realizations): their mean, sd and 95% interval per metric. 1: one run.
  int replicates = 1;
  std::optional<double> velocity_kmh;              ///< overrides settings.velocity_m_per_s
  RunSettings settings{};
  std::filesystem::path out_dir = "ntsu-out";
  bool write_files = true;
  /// The options the user gave (e.g. "--velocity"), for refusing those a command cannot honour.
  std::vector<std::string> given;
  /// The full DEM mode's own options (settings.soil_model == "dem").
  DemModeOptions dem{};
  /// Whether the command runs the DEM mode at all (simulate, doe, bench --dem-mode); the others
  /// refuse --soil-model dem.
  bool dem_mode_allowed = false;
};

/// The resolved base of a command's runs: cards loaded, units converted, everything validated.
struct RunBase {
  model::UnitParams unit;                             ///< the unit card as loaded
  std::optional<soil_surrogate::SoilCard> soil_card;  ///< --soil, when given
  soil_surrogate::SoilCard soil;                      ///< the base run's soil
  RunSettings settings;                               ///< with the field's units applied
  Json json;                                          ///< provenance of the base run
  field_data::CardSet cards = field_data::CardSet::defaults;  ///< the built-in set soil_for uses

  /// The soil at a cone index: --soil scaled to it, else the built-in card of the nearest level.
  [[nodiscard]] soil_surrogate::SoilCard soil_for(double cone_index_MPa) const;
};

/// Loads and validates: throws InputError listing every problem (option name and allowed range),
/// field_data::CardError for a bad card.
[[nodiscard]] RunBase resolve_run_base(const SimulateOptions& options);

/// Refuses every given option of `cannot` (option, why the command cannot honour it).
void refuse_options(const SimulateOptions& options,
                    const std::vector<std::pair<std::string, std::string>>& cannot);

/// The one range check of a cone index: empty when 0 < ci <= 5 MPa, else the problem, named by
/// `key` (the option or column).
[[nodiscard]] std::string cone_index_problem(double cone_index_MPa, const std::string& key);
/// Throws InputError with cone_index_problem() unless the cone index is in range.
void check_cone_index(double cone_index_MPa, const std::string& key);

/// The check of a surrogate's seeds per run (fit, validate --against dem): empty when 1 <= R <= 1000
/// and, for R > 1, the run has a random field for the seed to draw; else the problem, named by `key`.
[[nodiscard]] std::string replicates_problem(int replicates, const RunSettings& settings, const std::string& key);

}  // namespace ntsu::studies
