#include "ntsu/errors.hpp"
#include "ntsu/soil_surrogate/terrain.hpp"

#include <cmath>
#include <complex>
#include <numbers>
#include <random>
#include <stdexcept>

#include "ntsu/soil_surrogate/fft.hpp"

namespace ntsu::soil_surrogate {
namespace {

/// Uniform double in [0, 1) from the 53 high bits: the same on every standard library.
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

/// Field from one-sided spectral amplitudes a_k (k = 1..N/2-1) with random phases.
std::vector<double> synthesize(const std::vector<double>& amplitude, std::size_t n,
                               std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<std::complex<double>> half(n / 2 + 1, {0.0, 0.0});
  for (std::size_t k = 1; k < n / 2; ++k) {
    const double phase = 2.0 * std::numbers::pi * uniform01(rng);
    half[k] = std::polar(0.5 * amplitude[k], phase);
  }
  return inverse_real_fft(half, n);
}

}  // namespace

PeriodicProfile::PeriodicProfile(double x_start_m, double spacing_m, std::vector<double> values)
    : x0_(x_start_m), spacing_(spacing_m), v_(std::move(values)) {
  if (v_.size() < 4 || !(spacing_ > 0.0)) {
    throw InputError("PeriodicProfile: need >= 4 samples and a positive spacing");
  }
  // Periodic cubic spline: second derivatives m from m[i-1] + 4 m[i] + m[i+1] = 6 d2y[i] / dx^2.
  // The system is circulant, hence diagonal in Fourier space: m_k = r_k / (4 + 2 cos(2 pi k / n)).
  const std::size_t n = v_.size();
  std::vector<double> rhs(n);
  const double scale = 6.0 / (spacing_ * spacing_);
  for (std::size_t i = 0; i < n; ++i) {
    rhs[i] = scale * (v_[(i + 1) % n] - 2.0 * v_[i] + v_[(i + n - 1) % n]);
  }
  std::vector<std::complex<double>> r = forward_real_fft(rhs);
  for (std::size_t k = 0; k < r.size(); ++k) {
    const double theta = 2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(n);
    r[k] /= (4.0 + 2.0 * std::cos(theta)) * static_cast<double>(n);  // FFTW is unnormalized
  }
  m_ = inverse_real_fft(r, n);
}

void PeriodicProfile::locate(double x, std::size_t& i, double& s) const {
  const double u = (x - x0_) / spacing_;
  const double cell = std::floor(u);
  s = u - cell;
  const auto n = static_cast<long long>(v_.size());
  auto j = static_cast<long long>(cell);
  if (j < 0 || j >= n) {
    j %= n;
    if (j < 0) j += n;
  }
  i = static_cast<std::size_t>(j);
}

PeriodicProfile::Place PeriodicProfile::place(double x) const {
  Place at;
  if (!v_.empty()) locate(x, at.i, at.s);
  return at;
}

/// The spline on cell i at fraction s: its value, and its slope when asked for (one formula for both
/// of the public lookups).
inline double PeriodicProfile::spline(const Place& at, double* slope) const {
  const std::size_t i = at.i;
  const double s = at.s;
  const std::size_t k = i + 1 == v_.size() ? 0 : i + 1;
  const double h = spacing_, a = 1.0 - s;
  const double m0 = m_[i], m1 = m_[k];
  if (slope) *slope = (v_[k] - v_[i]) / h + h / 6.0 * ((1.0 - 3.0 * a * a) * m0 + (3.0 * s * s - 1.0) * m1);
  return a * v_[i] + s * v_[k] + h * h / 6.0 * ((a * a * a - a) * m0 + (s * s * s - s) * m1);
}

void PeriodicProfile::evaluate(const Place& at, double& value, double& slope) const {
  if (v_.empty()) {
    value = slope = 0.0;
    return;
  }
  value = spline(at, &slope);
}

double PeriodicProfile::value(const Place& at) const { return v_.empty() ? 0.0 : spline(at, nullptr); }

void PeriodicProfile::evaluate(double x, double& value, double& slope) const { evaluate(place(x), value, slope); }

double PeriodicProfile::value(double x) const { return value(place(x)); }

double PeriodicProfile::slope(double x) const {
  double v, d;
  evaluate(x, v, d);
  return d;
}

std::optional<double> iso8608_class_psd(std::string_view c) {
  if (c.size() != 1) return std::nullopt;
  const char u = static_cast<char>(std::toupper(static_cast<unsigned char>(c[0])));
  if (u < 'A' || u > 'H') return std::nullopt;
  return 16e-6 * std::pow(4.0, u - 'A');
}

FieldGrid grid_covering(double x_start_m, double length_m, double spacing_m,
                        std::size_t min_samples) {
  FieldGrid g;
  g.x_start_m = x_start_m;
  g.spacing_m = spacing_m;
  std::size_t n = 4;
  while (n < min_samples || static_cast<double>(n) * spacing_m < length_m) n *= 2;
  g.samples = n;
  return g;
}

PeriodicProfile synthesize_roughness(const RoughnessSpec& spec, const FieldGrid& grid,
                                     std::uint64_t seed) {
  const std::size_t n = grid.samples;
  const double dn = 1.0 / (static_cast<double>(n) * grid.spacing_m);
  constexpr double n0 = 0.1;
  std::vector<double> a(n / 2, 0.0);
  for (std::size_t k = 1; k < n / 2; ++k) {
    const double nk = static_cast<double>(k) * dn;
    if (nk > spec.max_wavenumber_cycles_per_m) break;
    const double gd = spec.psd_at_n0_m3 * std::pow(nk / n0, -spec.waviness);
    a[k] = std::sqrt(2.0 * gd * dn);
  }
  return {grid.x_start_m, grid.spacing_m, synthesize(a, n, seed)};
}

PeriodicProfile synthesize_gaussian_field(double l, double max_wavenumber, const FieldGrid& grid,
                                          std::uint64_t seed) {
  const std::size_t n = grid.samples;
  const double dn = 1.0 / (static_cast<double>(n) * grid.spacing_m);
  // One-sided PSD of exp(-|r|/l): G(n) = 4 l / (1 + (2 pi n l)^2); normalized to unit variance
  // of the discrete sum so that the field's variance is exactly 1 in expectation.
  std::vector<double> a(n / 2, 0.0);
  double variance = 0.0;
  for (std::size_t k = 1; k < n / 2; ++k) {
    const double nk = static_cast<double>(k) * dn;
    if (nk > max_wavenumber) break;
    const double w = 2.0 * std::numbers::pi * nk * l;
    const double g = 4.0 * l / (1.0 + w * w);
    a[k] = std::sqrt(2.0 * g * dn);
    variance += 0.5 * a[k] * a[k];
  }
  for (double& x : a) x /= std::sqrt(variance);
  return {grid.x_start_m, grid.spacing_m, synthesize(a, n, seed)};
}

std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

}  // namespace ntsu::soil_surrogate
