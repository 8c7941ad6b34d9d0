#pragma once
/// Seeded one-dimensional random fields along the travel direction x (MODEL.md section 5).
///
/// Surface roughness h(x) from an ISO 8608 displacement PSD G_d(n) = G_d(n0) (n/n0)^-w,
/// n0 = 0.1 cycles/m, w = 2, synthesized as a sum of cosines with random phases by an inverse FFT:
///   h(x) = sum_k sqrt(2 G_d(n_k) dn) cos(2 pi n_k x + phase_k),  n_min <= n_k <= n_max.
/// Heterogeneity H(x) = exp(sigma g(x) - sigma^2/2), sigma^2 = ln(1 + cv^2), g a unit Gaussian
/// field with exponential correlation exp(-|dx|/l) (spectral synthesis, same grid, band-limited
/// like the roughness).
/// Both are periodic over the grid length, interpolated by periodic cubic splines (C2: the
/// integrator sees no kinks in the forces as contacts cross grid nodes), and the same
/// for the same seed on every platform (std::mt19937_64, its bits mapped to doubles here).

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ntsu::soil_surrogate {

/// A periodic, uniformly sampled profile with periodic cubic-spline (C2) interpolation.
class PeriodicProfile {
 public:
  PeriodicProfile() = default;
  PeriodicProfile(double x_start_m, double spacing_m, std::vector<double> values);
  [[nodiscard]] double value(double x_m) const;
  [[nodiscard]] double slope(double x_m) const;
  /// Value and slope in one lookup.
  void evaluate(double x_m, double& value, double& slope) const;
  /// Where x falls on the grid: cell i and the fraction s of it. Profiles on one grid (same_grid)
  /// share one place: the same values as the calls by x, from one lookup.
  struct Place {
    std::size_t i = 0;
    double s = 0.0;
  };
  [[nodiscard]] Place place(double x_m) const;
  void evaluate(const Place& at, double& value, double& slope) const;
  [[nodiscard]] double value(const Place& at) const;
  [[nodiscard]] bool same_grid(const PeriodicProfile& other) const {
    return x0_ == other.x0_ && spacing_ == other.spacing_ && v_.size() == other.v_.size();
  }
  [[nodiscard]] double length_m() const { return spacing_ * static_cast<double>(v_.size()); }
  [[nodiscard]] double spacing_m() const { return spacing_; }
  [[nodiscard]] const std::vector<double>& samples() const { return v_; }
  [[nodiscard]] bool empty() const { return v_.empty(); }

 private:
  void locate(double x, std::size_t& i, double& s) const;
  [[nodiscard]] double spline(const Place& at, double* slope) const;
  double x0_ = 0.0;
  double spacing_ = 1.0;
  std::vector<double> v_;
  std::vector<double> m_;  ///< spline second derivatives at the samples
};

/// ISO 8608 class letter A..H to G_d(n0) in m^3 (A 16e-6, each class 4x the one before).
[[nodiscard]] std::optional<double> iso8608_class_psd(std::string_view class_letter);

struct FieldGrid {
  double x_start_m = -2.0;
  double spacing_m = 0.02;
  std::size_t samples = 2048;  ///< a power of two
};

/// Smallest power-of-two grid of the given spacing that covers length_m (at least min_samples).
[[nodiscard]] FieldGrid grid_covering(double x_start_m, double length_m, double spacing_m,
                                      std::size_t min_samples = 2048);

struct RoughnessSpec {
  double psd_at_n0_m3 = 64e-6;  ///< G_d(n0), class B
  double waviness = 2.0;        ///< w
  double max_wavenumber_cycles_per_m = 5.0;  ///< shorter waves are filtered by the contacts
};

[[nodiscard]] PeriodicProfile synthesize_roughness(const RoughnessSpec& spec, const FieldGrid& grid,
                                                   std::uint64_t seed);

/// Unit-variance Gaussian field with exponential correlation length l (m), band-limited to
/// max_wavenumber (the soil-engaging parts average shorter variations over their footprints);
/// the variance is renormalized to 1 over the retained band.
[[nodiscard]] PeriodicProfile synthesize_gaussian_field(double correlation_length_m,
                                                        double max_wavenumber_cycles_per_m,
                                                        const FieldGrid& grid, std::uint64_t seed);

/// Independent, reproducible stream seeds derived from a run seed (splitmix64).
[[nodiscard]] std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream);

}  // namespace ntsu::soil_surrogate
