// FFT amplitude spectrum and peak metrics (MODEL.md section 6).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "ntsu/run/metrics.hpp"

using namespace ntsu::studies;

namespace {
std::vector<double> sine(double amp, double f, double fs, std::size_t n, double offset = 0.0) {
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = offset + amp * std::sin(2 * std::numbers::pi * f * static_cast<double>(i) / fs + 0.3);
  }
  return x;
}
}  // namespace

TEST(Spectrum, OnBinSineGivesItsAmplitudeAndFrequency) {
  const double fs = 1000.0;
  const std::size_t n = 1500;  // 1.5 s window, 0.667 Hz bins
  const auto x = sine(0.009, 4 * fs / n, fs, n, 0.35);  // offset removed with the mean
  const Spectrum s = amplitude_spectrum(x, fs);
  EXPECT_NEAR(s.resolution_Hz, fs / n, 1e-12);
  const SpectralPeak p = main_peak(s);
  EXPECT_NEAR(p.amplitude, 0.009, 1e-12);
  EXPECT_NEAR(p.frequency_Hz, 4 * fs / n, 1e-12);
}

TEST(Spectrum, HannInterpolatedPeakOfAnOffBinSine) {
  const double fs = 1000.0;
  const std::size_t n = 1500;
  const double f = 5.3 * fs / n;
  const auto x = sine(0.004, f, fs, n);
  const SpectralPeak p = hann_interpolated_peak(x, fs);
  EXPECT_NEAR(p.frequency_Hz, f, 0.05 * fs / n);
  EXPECT_NEAR(p.amplitude, 0.004, 0.02 * 0.004);
  // the plain FFT peak is off by the scalloping loss
  EXPECT_LT(main_peak(amplitude_spectrum(x, fs)).amplitude, 0.004);
}

TEST(Spectrum, TwoSinesLargerOneWins) {
  const double fs = 1000.0;
  const std::size_t n = 2000;
  auto x = sine(0.002, 3.0, fs, n);
  const auto y = sine(0.005, 7.5, fs, n);
  for (std::size_t i = 0; i < n; ++i) x[i] += y[i];
  const SpectralPeak p = main_peak(amplitude_spectrum(x, fs));
  EXPECT_NEAR(p.frequency_Hz, 7.5, 1e-9);
  EXPECT_NEAR(p.amplitude, 0.005, 1e-9);
}
