#include "ntsu/field_data/cone_target.hpp"

#include <fmt/format.h>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/table.hpp"

namespace ntsu::field_data {
namespace dem = soil_surrogate::dem;

namespace {

dem::CalibrationTarget target_from(const Table& t) {
  const std::string& src = t.source();
  if (!t.has_column("depth_mm") || !t.has_column("ci_MPa")) {
    throw InputError(fmt::format("{}:{}: the header needs the columns depth_mm and ci_MPa (columns: {})", src,
                                 t.header_line(), t.column_list()));
  }
  dem::CalibrationTarget target;
  target.depth_mm = t.numeric("depth_mm");
  target.ci_MPa = t.numeric("ci_MPa");
  for (std::size_t i = 0; i < t.rows(); ++i) {
    const double d = target.depth_mm[i], c = target.ci_MPa[i];
    if (!(d >= 0.0 && d <= 1000.0)) {
      throw InputError(fmt::format("{}:{}: depth_mm must be in [0, 1000] (got {})", src, t.line_of(i), d));
    }
    if (!(c > 0.0 && c <= 20.0)) {
      throw InputError(fmt::format("{}:{}: ci_MPa must be in (0, 20] (got {})", src, t.line_of(i), c));
    }
    if (i > 0 && !(d > target.depth_mm[i - 1])) {
      throw InputError(fmt::format("{}:{}: depth_mm must increase (got {} after {})", src, t.line_of(i), d,
                                   target.depth_mm[i - 1]));
    }
  }
  return target;
}

}  // namespace

dem::CalibrationTarget load_cone_target(const std::filesystem::path& file) {
  return target_from(Table::read_csv(file));
}

dem::CalibrationTarget parse_cone_target(std::string_view text, const std::string& source) {
  return target_from(Table::parse_csv(text, source));
}

}  // namespace ntsu::field_data
