#pragma once
/// Soil card: what the runtime soil law knows about one soil (MODEL.md section 5).
///
///   opener   F_v = N_v w_o CIbar(d) H(x) l(d) (1 + beta_v v^2) + c_v d',  l(d) = sqrt(2 R_o d - d^2)
///            F_h = N_h w_o CIbar(d) H(x) d (1 + beta_h v^2)
///   wheels   F = N_w b CIbar(z_s) H(x) sqrt(2 r z_s - z_s^2), in series with the tyre:
///            F = k_t (z - z_s); plus c_w z'; rolling resistance F tan(alpha/2) c_rr
/// CI(z) piecewise linear in depth (Pa), CIbar(d) its mean over 0..d, H(x) the lognormal
/// heterogeneity multiplier (mean 1). Forces never pull (F >= 0).

#include <algorithm>
#include <cstddef>
#include <string>
#include <vector>

namespace ntsu::soil_surrogate {

/// Cone index against depth below the local surface, piecewise linear, constant past the ends.
class ConeIndexProfile {
 public:
  ConeIndexProfile() = default;
  ConeIndexProfile(std::vector<double> depth_m, std::vector<double> cone_index_Pa);
  /// Uniform profile 0..0.1 m.
  static ConeIndexProfile uniform(double cone_index_Pa);

  [[nodiscard]] double at(double depth_m) const;
  /// Mean over 0..depth (Pa); at depth 0 the surface value.
  [[nodiscard]] double mean_to(double depth_m) const;
  /// at(depth) and mean_to(depth) from one search of the depths; the same values, bit for bit.
  void at_and_mean_to(double depth_m, double& cone_index_Pa, double& mean_Pa) const;
  /// Mean over 0..0.1 m, the usual single figure.
  [[nodiscard]] double mean_0_100mm() const { return mean_to(0.1); }
  [[nodiscard]] const std::vector<double>& depths_m() const { return depth_; }
  /// Every value equal (CI and its means constant with depth).
  [[nodiscard]] bool is_uniform() const { return uniform_; }
  [[nodiscard]] const std::vector<double>& values_Pa() const { return ci_; }
  /// Problems with key names relative to "cone_index"; empty when valid.
  [[nodiscard]] std::vector<std::string> validate() const;
  /// Multiply every value by factor.
  [[nodiscard]] ConeIndexProfile scaled(double factor) const;

 private:
  std::vector<double> depth_;
  std::vector<double> ci_;
  /// The first depth_[i] > z (std::upper_bound's index), for depth_.front() < z < depth_.back().
  [[nodiscard]] std::size_t upper(double z) const;

  std::vector<double> cumulative_;  ///< integral of CI from 0 to depth_[i] (Pa m)
  bool uniform_ = false;            ///< every value equal: CI and its means are constant
  /// Depths about evenly spaced (within a tenth of a step): upper() guesses the index from the
  /// spacing and corrects it by a step or two instead of a binary search.
  bool even_ = false;
  double per_step_ = 0.0;  ///< (points - 1) / (last depth - first depth)
};

// The look-ups, inline: the soil law calls them several times in each model evaluation, the two
// wheels' solves side by side.
inline std::size_t ConeIndexProfile::upper(double z) const {
  const std::size_t n = depth_.size();
  if (!(z > depth_.front())) return n - 1;  // NaN: in range (the callers' other z are inside)
  if (!even_) {
    return static_cast<std::size_t>(std::upper_bound(depth_.begin(), depth_.end(), z) - depth_.begin());
  }
  // each depth within a tenth of a step of its even place: the guess is off by a step at most
  auto i = std::min(static_cast<std::size_t>((z - depth_.front()) * per_step_) + 1, n - 1);
  while (i + 1 < n && depth_[i] <= z) ++i;
  while (i > 1 && depth_[i - 1] > z) --i;
  return i;
}

inline double ConeIndexProfile::at(double z) const {
  if (uniform_) return ci_.front();
  if (z <= depth_.front()) return ci_.front();
  if (z >= depth_.back()) return ci_.back();
  const std::size_t i = upper(z);
  const double s = (z - depth_[i - 1]) / (depth_[i] - depth_[i - 1]);
  return ci_[i - 1] + s * (ci_[i] - ci_[i - 1]);
}

inline double ConeIndexProfile::mean_to(double d) const {
  if (uniform_) return ci_.front();
  if (d <= 0.0) return at(0.0);
  double integral = 0.0;
  if (d <= depth_.front()) {
    integral = ci_.front() * d;
  } else if (d >= depth_.back()) {
    integral = cumulative_.back() + ci_.back() * (d - depth_.back());
  } else {
    const std::size_t i = upper(d);
    integral = cumulative_[i - 1] + 0.5 * (ci_[i - 1] + at(d)) * (d - depth_[i - 1]);
  }
  return integral / d;
}

inline void ConeIndexProfile::at_and_mean_to(double z, double& ci, double& mean) const {
  if (uniform_ || z <= 0.0 || z <= depth_.front() || z >= depth_.back()) {
    ci = at(z);
    mean = mean_to(z);
    return;
  }
  // mean_to's and at()'s arithmetic, their one search shared
  const std::size_t i = upper(z);
  const double s = (z - depth_[i - 1]) / (depth_[i] - depth_[i - 1]);
  ci = ci_[i - 1] + s * (ci_[i] - ci_[i - 1]);
  mean = (cumulative_[i - 1] + 0.5 * (ci_[i - 1] + ci) * (z - depth_[i - 1])) / z;
}

struct HeterogeneityParams {
  double coefficient_of_variation = 0.15;  ///< of the lognormal multiplier H(x)
  double correlation_length_m = 0.20;      ///< exponential correlation exp(-|dx|/l)
};

struct OpenerLawParams {
  double bearing_coefficient = 2.1;            ///< N_v (-)
  double speed_coefficient_s2_per_m2 = 0.02;   ///< beta_v
  double damping_N_s_per_m = 500.0;            ///< c_v
  double draft_coefficient = 1.0;              ///< N_h (-)
  double draft_speed_coefficient_s2_per_m2 = 0.05;  ///< beta_h
  /// p_v, p_h: the vertical force and the draft times (d / d_ref)^p, d_ref = kOpenerReferenceDepth_m
  /// (0: the law of MODEL.md section 5; the DEM's tool tests want more, see ntsu calibrate --forces).
  double depth_exponent = 0.0;
  double draft_depth_exponent = 0.0;
};
/// The reference depth of the opener law's depth exponents (m): the study's working depths.
inline constexpr double kOpenerReferenceDepth_m = 0.04;

struct WheelLawParams {
  double bearing_coefficient = 0.2;            ///< N_w (-)
  double damping_N_s_per_m = 300.0;            ///< c_w
  double rolling_resistance_factor = 1.0;      ///< c_rr (-)
};

struct SoilCard {
  std::string name = "soil";
  std::string status = "first estimate";  ///< e.g. "first estimate", "calibrated"
  std::string provenance;
  double nominal_cone_index_Pa = 0.18e6;  ///< the level this card stands for
  ConeIndexProfile cone_index = ConeIndexProfile::uniform(0.18e6);
  HeterogeneityParams heterogeneity{};
  OpenerLawParams opener{};
  WheelLawParams wheel{};

  [[nodiscard]] std::vector<std::string> validate() const;
};

}  // namespace ntsu::soil_surrogate
