#pragma once
// Numbers in the DEM's validation messages: six significant digits.

#include <sstream>
#include <string>

namespace ntsu::soil_surrogate::dem::detail {

inline std::string message_number(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

}  // namespace ntsu::soil_surrogate::dem::detail
