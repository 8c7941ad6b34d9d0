#pragma once
/// Unit and soil cards (TOML): loading with every problem reported at once, naming the file, the
/// line and the key with its allowed range; the shipped cards, built into the library.

#include "ntsu/errors.hpp"
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "ntsu/model/unit_params.hpp"
#include "ntsu/soil_surrogate/soil_card.hpp"

namespace ntsu::field_data {

/// A card could not be read or is invalid; what() lists every problem, one per line.
class CardError : public InputError {
 public:
  CardError(const std::string& source, const std::vector<std::string>& problems);
  [[nodiscard]] const std::vector<std::string>& problems() const { return problems_; }

 private:
  std::vector<std::string> problems_;
};

[[nodiscard]] model::UnitParams load_unit_card(const std::filesystem::path& file);
[[nodiscard]] model::UnitParams parse_unit_card(std::string_view text, const std::string& source);
[[nodiscard]] soil_surrogate::SoilCard load_soil_card(const std::filesystem::path& file);
[[nodiscard]] soil_surrogate::SoilCard parse_soil_card(std::string_view text,
                                                       const std::string& source);

/// A soil card as TOML text in the shipped format (parse_soil_card reads it back exactly).
[[nodiscard]] std::string format_soil_card(const soil_surrogate::SoilCard& card,
                                           const std::string& header_comment);

/// The card text with one numeric value replaced (`key` as "section.key"), keeping every comment
/// and the layout; a non-empty `note` is put in brackets at the start of the line's comment (the
/// comment that described the old value); throws std::invalid_argument when the key is not in the text.
[[nodiscard]] std::string set_card_value(std::string_view text, std::string_view key, double value,
                                         std::string_view note = {});

/// The two sets of built-in cards. `defaults`: what every command runs on unless given a card, the
/// cards `ntsu fit` made from the 12 published runs (field_data/calibrated/: the unit card and the
/// three soil cards). `uncalibrated`: the cards that fit starts from, the reference unit as assumed
/// (field_data/units/reference_unit.toml) and the DEM-made soil cards (field_data/soils/).
enum class CardSet { defaults, uncalibrated };

/// The built-in unit card of a set: its repository path, its text, the unit.
[[nodiscard]] std::string_view builtin_unit_card_file(CardSet set = CardSet::defaults);
[[nodiscard]] std::string_view builtin_unit_card_text(CardSet set = CardSet::defaults);
[[nodiscard]] model::UnitParams builtin_unit(CardSet set = CardSet::defaults);

/// The study's 19-run layout and Table 5 levels (field_data/reference/doe_design_paper.csv and
/// doe_levels.csv), built in like the cards.
[[nodiscard]] std::string_view builtin_paper_design_csv();
[[nodiscard]] std::string_view builtin_doe_levels_csv();

struct BuiltinSoil {
  double cone_index_MPa;
  std::string_view file;  ///< path in the repository
  std::string_view text;
};
/// The built-in soil cards of a set for the study's three cone-index levels (0.12, 0.18, 0.25 MPa).
[[nodiscard]] const std::vector<BuiltinSoil>& builtin_soils(CardSet set = CardSet::defaults);

/// The card with its cone-index profile scaled so that its 0-100 mm mean is cone_index_MPa
/// (unchanged, name and provenance included, when it already is).
[[nodiscard]] soil_surrogate::SoilCard scaled_to_cone_index(soil_surrogate::SoilCard card,
                                                            double cone_index_MPa);

/// The shipped card of the nearest level, its cone-index profile scaled so that its 0-100 mm
/// mean equals cone_index_MPa (exactly the card itself at a shipped level).
[[nodiscard]] soil_surrogate::SoilCard builtin_soil_for_cone_index(double cone_index_MPa,
                                                                  CardSet set = CardSet::defaults);

}  // namespace ntsu::field_data
