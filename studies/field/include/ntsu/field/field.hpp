#pragma once
/// Field accelerometer records (`ntsu field`) and their validation against simulations
/// (`ntsu validate`).
///
/// Processing of a record a_c(t_i), channels c, sample rate fs (all channels the same way):
///  1. unit: m/s2 as given, or g = 9.80665 m/s^2;
///  2. a least-squares line is removed from each channel over the whole record (sensor offset,
///     gravity and a slow drift; their double integral would dominate everything else);
///  3. the record is extended at both ends by its odd reflection, a(T+s) = -a(T-s), so that the
///     displacement continues as its point reflection 2 y(T) - y(T-s) (same value and slope,
///     bounded: no parabola or ramp is invented at the ends), tapered to zero by a half cosine
///     over the extension (as long as the record);
///  4. in the frequency domain (one real FFT of the extended record), zero phase:
///       low-pass   L(f) = 1 / (1 + (f / f_lp)^8)            (default f_lp = 50 Hz)
///       high-pass  H(f) = 1 / (1 + (f_hp / f)^8)            (default f_hp = 1 Hz)
///     i.e. the magnitude of a 4th-order Butterworth applied forward and backward (|B|^2), with
///     no phase shift; and the double integration
///       D(f) = -A(f) L(f) H(f) / (2 pi f)^2,  D(0) = 0,
///     so the displacement does not drift. Effect on amplitudes: x 0.5 at f_hp, x 0.996 at 2 f_hp,
///     > 0.9999 from 4 f_hp up; x 1/257 at f_hp / 2 (motion below the cutoff is removed, as it
///     must be: it cannot be told from sensor drift). Keep f_hp below the band of interest
///     (the study's band is 4-10 Hz). The low-pass halves amplitudes at f_lp.
///  5. stable phase: given (START:END, samples START <= t < END, as `ntsu simulate` uses
///     settle <= t < duration), or detected: the longest stretch where the centred moving RMS
///     (window 0.5 s) of the mean channel's filtered acceleration stays within +-50 % of its
///     median, searched away from the record's ends by min(0.5 / f_hp, 10 % of the record) at
///     each end (where the filters' end effects live); the detected window is reported;
///  6. metrics over the window with exactly the definitions of `ntsu simulate` (metrics.hpp):
///     max_amplitude_mm / main_frequency_Hz = largest single-sided FFT amplitude 2|X_k|/N of the
///     displacement (mean over the window removed) and its frequency; the Hann-interpolated peak
///     (max_amplitude_interp_mm, main_frequency_interp_Hz); frame_acceleration_rms_m_per_s2 = RMS
///     of the low-passed acceleration with its window mean removed; window_length_s = N / fs;
///     frequency_resolution_Hz = fs / N. Per channel and for the mean channel (the channels
///     averaged sample by sample: the frame's mean motion), which gives the top-level metrics.
///
/// A record needs at least 64 samples and a duration of at least 1 / f_hp; a window, at least 16
/// samples; f_lp must lie below fs / 2; the time column must increase, each step within 10 % of
/// the mean step (uniform sampling); a rate given beside a time column must agree within 1 %.
///
/// Every input problem throws FieldError (a std::invalid_argument) naming the file, the 1-based
/// line and the column where one applies; nothing is written then.

#include "ntsu/errors.hpp"
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "ntsu/field_data/accelerometer.hpp"
#include "ntsu/run/outputs.hpp"

namespace ntsu::studies {

class FieldError : public InputError {
 public:
  using InputError::InputError;
};

using field_data::kStandardGravity_m_per_s2;

struct FieldOptions {
  std::filesystem::path input;                 ///< CSV record ('#' comment lines allowed)
  std::optional<double> rate_Hz;               ///< sample rate; required without a time column,
                                               ///< checked against it (1 %) when both are given
  std::string time_column = "time_s";          ///< used when present in the file
  std::vector<std::string> columns;            ///< channels; default every column but the time
  std::string unit = "m/s2";                   ///< "m/s2" or "g" (9.80665 m/s^2)
  double lowpass_Hz = 50.0;                    ///< must be below fs / 2
  double highpass_Hz = 1.0;                    ///< > 0, below lowpass_Hz
  std::optional<std::pair<double, double>> window_s;  ///< stable phase [start, end) s; detected if unset
  std::optional<double> velocity_m_per_s;      ///< working velocity of the record (recorded for
                                               ///< `ntsu validate`, inputs.velocity_m_per_s)
  std::filesystem::path out_dir = "ntsu-field";
};

struct ChannelMetrics {
  std::string name;                            ///< column name, or "mean"
  double max_amplitude_mm = 0.0;
  double main_frequency_Hz = 0.0;
  double max_amplitude_interp_mm = 0.0;
  double main_frequency_interp_Hz = 0.0;
  double frame_acceleration_rms_m_per_s2 = 0.0;
};

struct FieldResult {
  FieldOptions options;
  double sample_rate_Hz = 0.0;
  std::string rate_source;                     ///< "time column", "--rate" or "both (agree)"
  std::vector<std::string> channels;
  std::vector<double> time_s;                  ///< the whole record
  std::vector<std::vector<double>> displacement_m;  ///< [channel][sample], channels then mean
  double window_start_s = 0.0, window_end_s = 0.0;
  bool window_detected = false;
  std::size_t window_begin = 0, window_end = 0;     ///< sample indices [begin, end)
  double window_length_s = 0.0, frequency_resolution_Hz = 0.0;
  std::vector<ChannelMetrics> metrics;         ///< per channel, then "mean"
  std::vector<double> spectrum_frequency_Hz;   ///< of the window, bins 1..N/2
  std::vector<std::vector<double>> spectrum_mm;  ///< [channel][bin], channels then mean
  [[nodiscard]] const ChannelMetrics& mean() const { return metrics.back(); }
};

/// Reads and processes a record (no files written). Throws FieldError.
[[nodiscard]] FieldResult process_field(const FieldOptions& options);

/// field.json content: version, command, inputs (with the filter and window description),
/// the mean channel's metrics as top-level keys (as in summary.json), and "channels".
[[nodiscard]] Json field_json(const FieldResult& r);

/// `ntsu field`: processes the record, then writes DIR/field.json, DIR/displacement.csv
/// (time_s, <channel>_mm ..., mean_mm, in_window; every sample, window mean removed) and
/// DIR/spectrum.csv (frequency_Hz, <channel>_mm ..., mean_mm; the window's amplitude spectrum)
/// atomically. The output directory is checked before processing. Returns a short text report.
/// Throws FieldError (bad input) or OutputError (directory).
std::string run_field(const FieldOptions& options);

struct ValidateOptions {
  /// Measured side: field.json files of `ntsu field`, or field record CSVs (processed on the fly
  /// with default FieldOptions). Empty: the study's own figures (field_test).
  std::vector<std::filesystem::path> field;
  /// Simulated side: `ntsu simulate` output directories (or their summary.json files).
  std::vector<std::filesystem::path> sim_dirs;
  /// The study's field test as data; default field_data/reference/field_test.toml.
  std::filesystem::path field_test;
  double velocity_tolerance_m_per_s = 0.03;    ///< matching by inputs.velocity_m_per_s
  std::filesystem::path out_dir = "ntsu-validate";
};

struct ValidationRow {
  double velocity_m_per_s = 0.0;
  std::optional<double> measured_max_amplitude_mm, measured_main_frequency_Hz;
  double simulated_max_amplitude_mm = 0.0, simulated_main_frequency_Hz = 0.0;
  std::optional<double> amplitude_error_mm;    ///< |simulated - measured| (field records only)
  std::optional<double> study_amplitude_error_mm;  ///< the study's stated error at this speed
  bool simulated_in_band = false;
  std::optional<bool> measured_in_band;
  std::optional<bool> both_in_band;            ///< field records only
  std::string measured_source, simulated_source;
};

struct Validation {
  std::string mode;                            ///< "field records" or "study figures"
  double band_low_Hz = 4.0, band_high_Hz = 10.0;
  std::vector<ValidationRow> rows;             ///< sorted by velocity
};

/// Builds the comparison (no files written). Throws FieldError naming the file for a missing or
/// unreadable input, a missing key, or a simulation that matches no measured speed.
[[nodiscard]] Validation validate(const ValidateOptions& options);
[[nodiscard]] Json validation_json(const Validation& v, const ValidateOptions& options);

/// `ntsu validate`: writes DIR/validation.csv and DIR/validation.json atomically; returns the
/// table as text.
std::string run_validate(const ValidateOptions& options);

}  // namespace ntsu::studies
