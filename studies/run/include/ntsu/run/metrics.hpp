#pragma once
/// Metrics of one run (MODEL.md section 6) and the FFT amplitude spectrum they use.
///
/// Amplitude spectrum of a record x_0..x_{N-1} (mean removed), sample rate fs:
///   A_k = 2 |X_k| / N,  f_k = k fs / N,  k = 1 .. N/2  (resolution fs / N = 1 / window length).
/// The main peak is the largest A_k; the interpolated peak uses a Hann window (amplitude / 0.5)
/// and a parabola through the log-magnitudes of the three bins around the maximum.

#include <vector>

namespace ntsu::studies {

struct Spectrum {
  std::vector<double> frequency_Hz;
  std::vector<double> amplitude;  ///< same unit as the record
  double resolution_Hz = 0.0;
};

struct SpectralPeak {
  double amplitude = 0.0;
  double frequency_Hz = 0.0;
};

/// Single-sided amplitude spectrum (bins 1..N/2) of x with its mean removed.
[[nodiscard]] Spectrum amplitude_spectrum(const std::vector<double>& x, double sample_rate_Hz);
[[nodiscard]] SpectralPeak main_peak(const Spectrum& s);
[[nodiscard]] SpectralPeak hann_interpolated_peak(const std::vector<double>& x,
                                                  double sample_rate_Hz);

struct RunMetrics {
  double seeding_intensity_mm = 0.0;   ///< Y1: mean GW bottom - opener bottom
  double furrow_depth_mm = 0.0;        ///< mean opener depth below the local surface
  double furrow_depth_cv = 0.0;
  double vertical_force_N = 0.0;       ///< Y2: mean total vertical soil reaction
  double vertical_force_std_N = 0.0;
  double draft_force_N = 0.0;          ///< mean total horizontal soil reaction
  double opener_vertical_force_N = 0.0;
  double gauge_wheel_force_N = 0.0;
  double press_wheel_force_N = 0.0;
  double max_amplitude_mm = 0.0;       ///< Y3: largest FFT amplitude of frame y
  double main_frequency_Hz = 0.0;
  double max_amplitude_interp_mm = 0.0;  ///< Hann window, interpolated
  double main_frequency_interp_Hz = 0.0;
  double window_length_s = 0.0;
  double frequency_resolution_Hz = 0.0;
  double frame_acceleration_rms_m_per_s2 = 0.0;
  long impacts = 0;                    ///< arm-handle contact onsets in the window
  double impact_rate_per_s = 0.0;
  long lower_stop_impacts = 0;
  double peak_contact_force_N = 0.0;   ///< largest handle force in the window
  double time_on_stop_fraction = 0.0;  ///< fraction of the window the arm is on the handle
  double gauge_wheel_contact_fraction = 0.0;  ///< fraction of window samples the GW is in soil
};

}  // namespace ntsu::studies
