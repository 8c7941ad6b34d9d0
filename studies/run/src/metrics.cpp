#include "ntsu/errors.hpp"
#include "ntsu/run/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <stdexcept>

#include "ntsu/soil_surrogate/fft.hpp"

namespace ntsu::studies {
namespace {

std::vector<double> demeaned(const std::vector<double>& x) {
  const double mean = std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(x.size());
  std::vector<double> y(x.size());
  std::transform(x.begin(), x.end(), y.begin(), [mean](double v) { return v - mean; });
  return y;
}

}  // namespace

Spectrum amplitude_spectrum(const std::vector<double>& x, double fs) {
  if (x.size() < 4) throw InputError("amplitude_spectrum: need at least 4 samples");
  const auto X = soil_surrogate::forward_real_fft(demeaned(x));
  const double n = static_cast<double>(x.size());
  Spectrum s;
  s.resolution_Hz = fs / n;
  for (std::size_t k = 1; k < X.size(); ++k) {
    // The Nyquist bin (even N) is not doubled.
    const bool nyquist = (x.size() % 2 == 0) && k == X.size() - 1;
    s.frequency_Hz.push_back(static_cast<double>(k) * s.resolution_Hz);
    s.amplitude.push_back((nyquist ? 1.0 : 2.0) * std::abs(X[k]) / n);
  }
  return s;
}

SpectralPeak main_peak(const Spectrum& s) {
  if (s.amplitude.empty()) return {};
  const auto it = std::max_element(s.amplitude.begin(), s.amplitude.end());
  const auto k = static_cast<std::size_t>(it - s.amplitude.begin());
  return {*it, s.frequency_Hz[k]};
}

SpectralPeak hann_interpolated_peak(const std::vector<double>& x, double fs) {
  std::vector<double> y = demeaned(x);
  const std::size_t n = y.size();
  for (std::size_t j = 0; j < n; ++j) {
    y[j] *= 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * static_cast<double>(j) /
                                  static_cast<double>(n)));
  }
  const auto X = soil_surrogate::forward_real_fft(y);
  std::vector<double> mag(X.size());
  for (std::size_t k = 0; k < X.size(); ++k) mag[k] = std::abs(X[k]);
  std::size_t kmax = 1;
  for (std::size_t k = 1; k + 1 < X.size(); ++k) {
    if (mag[k] > mag[kmax]) kmax = k;
  }
  double delta = 0.0;
  double peak = mag[kmax];
  if (kmax >= 1 && kmax + 1 < mag.size() && mag[kmax - 1] > 0.0 && mag[kmax + 1] > 0.0) {
    const double a = std::log(mag[kmax - 1]), b = std::log(mag[kmax]), c = std::log(mag[kmax + 1]);
    const double den = a - 2.0 * b + c;
    if (den < 0.0) {
      delta = 0.5 * (a - c) / den;
      peak = std::exp(b - 0.25 * (a - c) * delta);
    }
  }
  // Hann coherent gain 0.5: single-sided amplitude = 2 |X| / (0.5 N).
  return {4.0 * peak / static_cast<double>(n), (static_cast<double>(kmax) + delta) * fs /
                                                   static_cast<double>(n)};
}

}  // namespace ntsu::studies
