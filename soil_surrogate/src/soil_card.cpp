#include "ntsu/errors.hpp"
#include "ntsu/soil_surrogate/soil_card.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

namespace ntsu::soil_surrogate {

ConeIndexProfile::ConeIndexProfile(std::vector<double> depth_m, std::vector<double> cone_index_Pa)
    : depth_(std::move(depth_m)), ci_(std::move(cone_index_Pa)) {
  if (depth_.size() != ci_.size() || depth_.empty()) {
    throw InputError("cone_index: depth and value lists must be non-empty and equal");
  }
  cumulative_.assign(depth_.size(), 0.0);
  // The profile starts at depth_[0]; above it CI is constant at ci_[0].
  cumulative_[0] = ci_[0] * depth_[0];
  for (std::size_t i = 1; i < depth_.size(); ++i) {
    cumulative_[i] = cumulative_[i - 1] + 0.5 * (ci_[i] + ci_[i - 1]) * (depth_[i] - depth_[i - 1]);
  }
  uniform_ = std::all_of(ci_.begin(), ci_.end(), [&](double v) { return v == ci_.front(); });
  const std::size_t n = depth_.size();
  if (n >= 2 && depth_.back() > depth_.front()) {
    const double step = (depth_.back() - depth_.front()) / static_cast<double>(n - 1);
    even_ = true;
    for (std::size_t i = 1; i < n; ++i) even_ = even_ && std::abs(depth_[i] - depth_[i - 1] - step) <= 0.1 * step;
    per_step_ = 1.0 / step;
  }
}

ConeIndexProfile ConeIndexProfile::uniform(double cone_index_Pa) {
  return ConeIndexProfile({0.0, 0.1}, {cone_index_Pa, cone_index_Pa});
}

ConeIndexProfile ConeIndexProfile::scaled(double factor) const {
  std::vector<double> v = ci_;
  for (double& x : v) x *= factor;
  return {depth_, v};
}

std::vector<std::string> ConeIndexProfile::validate() const {
  std::vector<std::string> p;
  if (depth_.size() < 2) p.emplace_back("cone_index.depth_mm: needs at least 2 points");
  for (std::size_t i = 0; i < depth_.size(); ++i) {
    const std::string at_i = "[" + std::to_string(i) + "]";
    if (!std::isfinite(depth_[i]) || depth_[i] < 0.0) {
      p.push_back("cone_index.depth_mm" + at_i + ": must be >= 0");
    }
    if (i > 0 && !(depth_[i] > depth_[i - 1])) {
      p.push_back("cone_index.depth_mm" + at_i + ": depths must increase strictly");
    }
    if (!std::isfinite(ci_[i]) || ci_[i] <= 0.0 || ci_[i] > 20e6) {
      p.push_back(fmt::format("cone_index.ci_MPa{}: must be in (0, 20] MPa (got {:g})", at_i, ci_[i] / 1e6));
    }
  }
  if (!depth_.empty() && (depth_.front() > 1e-9 || depth_.back() < 0.1 - 1e-9)) {
    p.emplace_back("cone_index.depth_mm: the profile must cover 0 to at least 100 mm");
  }
  return p;
}

namespace {
void check_range(std::vector<std::string>& p, const char* key, double v, double lo, double hi) {
  if (!std::isfinite(v) || v < lo || v > hi) {
    p.push_back(fmt::format("{}: must be in [{:g}, {:g}] (got {:g})", key, lo, hi, v));
  }
}
}  // namespace

std::vector<std::string> SoilCard::validate() const {
  std::vector<std::string> p = cone_index.validate();
  check_range(p, "heterogeneity.coefficient_of_variation", heterogeneity.coefficient_of_variation,
              0.0, 2.0);
  check_range(p, "heterogeneity.correlation_length_m", heterogeneity.correlation_length_m, 0.01,
              100.0);
  check_range(p, "opener.bearing_coefficient", opener.bearing_coefficient, 0.0, 1e3);
  check_range(p, "opener.speed_coefficient_s2_per_m2", opener.speed_coefficient_s2_per_m2, -0.1, 10.0);
  check_range(p, "opener.damping_N_s_per_m", opener.damping_N_s_per_m, 0.0, 1e6);
  check_range(p, "opener.draft_coefficient", opener.draft_coefficient, 0.0, 1e3);
  check_range(p, "opener.draft_speed_coefficient_s2_per_m2", opener.draft_speed_coefficient_s2_per_m2,
              -0.1, 10.0);
  check_range(p, "opener.depth_exponent", opener.depth_exponent, -2.0, 5.0);
  check_range(p, "opener.draft_depth_exponent", opener.draft_depth_exponent, -2.0, 5.0);
  check_range(p, "wheel.bearing_coefficient", wheel.bearing_coefficient, 1e-6, 1e3);
  check_range(p, "wheel.damping_N_s_per_m", wheel.damping_N_s_per_m, 0.0, 1e6);
  check_range(p, "wheel.rolling_resistance_factor", wheel.rolling_resistance_factor, 0.0, 100.0);
  return p;
}

}  // namespace ntsu::soil_surrogate
