#include "ntsu/errors.hpp"
#include "ntsu/run/metrics.hpp"
#include "ntsu/run/run.hpp"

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

double mean_of(const std::vector<double>& v, std::size_t a, std::size_t b) {
  return std::accumulate(v.begin() + static_cast<long>(a), v.begin() + static_cast<long>(b), 0.0) /
         static_cast<double>(b - a);
}
double std_of(const std::vector<double>& v, std::size_t a, std::size_t b) {
  const double m = mean_of(v, a, b);
  double s = 0.0;
  for (std::size_t i = a; i < b; ++i) s += (v[i] - m) * (v[i] - m);
  return std::sqrt(s / static_cast<double>(b - a));
}

}  // namespace

RunMetrics compute_metrics(const TimeSeries& s, const std::vector<EventRecord>& events,
                           const StepStatistics& steps, const MetricsWindow& st) {
  // Stable window: samples with settle <= t < duration.
  std::size_t a = 0;
  while (a < s.size() && before_metrics_window(s.time_s[a], st.settle_s)) ++a;
  std::size_t b = s.size();
  while (b > a && s.time_s[b - 1] > st.duration_s - 0.5 / st.sample_rate_Hz) --b;
  RunMetrics m;
  if (b - a < 4) return m;
  const double window = static_cast<double>(b - a) / st.sample_rate_Hz;

  m.seeding_intensity_mm = 1e3 * mean_of(s.seeding_intensity_m, a, b);
  std::vector<double> depth(s.furrow_depth_m.begin() + static_cast<long>(a),
                            s.furrow_depth_m.begin() + static_cast<long>(b));
  for (double& d : depth) d = std::max(0.0, d);
  m.furrow_depth_mm = 1e3 * mean_of(depth, 0, depth.size());
  m.furrow_depth_cv = m.furrow_depth_mm > 0.0 ? 1e3 * std_of(depth, 0, depth.size()) / m.furrow_depth_mm : 0.0;
  m.vertical_force_N = mean_of(s.total_vertical_N, a, b);
  m.vertical_force_std_N = std_of(s.total_vertical_N, a, b);
  m.draft_force_N = mean_of(s.total_horizontal_N, a, b);
  m.opener_vertical_force_N = mean_of(s.opener_vertical_N, a, b);
  m.gauge_wheel_force_N = mean_of(s.gauge_wheel_vertical_N, a, b);
  m.press_wheel_force_N = mean_of(s.press_wheel_vertical_N, a, b);

  const std::vector<double> y(s.frame_y_m.begin() + static_cast<long>(a),
                              s.frame_y_m.begin() + static_cast<long>(b));
  const Spectrum spec = amplitude_spectrum(y, st.sample_rate_Hz);
  const SpectralPeak p = main_peak(spec);
  m.max_amplitude_mm = 1e3 * p.amplitude;
  m.main_frequency_Hz = p.frequency_Hz;
  const SpectralPeak hp = hann_interpolated_peak(y, st.sample_rate_Hz);
  m.max_amplitude_interp_mm = 1e3 * hp.amplitude;
  m.main_frequency_interp_Hz = hp.frequency_Hz;
  m.window_length_s = window;
  m.frequency_resolution_Hz = spec.resolution_Hz;

  double acc2 = 0.0;
  long gw_in = 0;
  for (std::size_t i = a; i < b; ++i) {
    acc2 += s.frame_acceleration_m_per_s2[i] * s.frame_acceleration_m_per_s2[i];
    gw_in += s.gauge_wheel_vertical_N[i] > 0.0 ? 1 : 0;
  }
  m.frame_acceleration_rms_m_per_s2 = std::sqrt(acc2 / static_cast<double>(b - a));
  m.gauge_wheel_contact_fraction = static_cast<double>(gw_in) / static_cast<double>(b - a);

  for (const EventRecord& e : events) {
    if (!e.onset || e.time_s < st.settle_s || e.time_s > st.duration_s) continue;
    if (e.kind == model::EventKind::handle_stop) ++m.impacts;
    if (e.kind == model::EventKind::lower_stop) ++m.lower_stop_impacts;
  }
  m.impact_rate_per_s = static_cast<double>(m.impacts) / (st.duration_s - st.settle_s);
  m.peak_contact_force_N = steps.peak_handle_force_in_window_N;
  m.time_on_stop_fraction = steps.time_on_stop_in_window_s / (st.duration_s - st.settle_s);
  return m;
}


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
