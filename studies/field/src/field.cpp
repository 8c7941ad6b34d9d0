#include "ntsu/field/field.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <numeric>

#include "ntsu/soil_surrogate/fft.hpp"
#include "ntsu/run/metrics.hpp"
#include "ntsu/field_data/accelerometer.hpp"
#include "ntsu/field_data/files.hpp"

#ifndef NTSU_SOURCE_DIR
#define NTSU_SOURCE_DIR "."
#endif

namespace ntsu::studies {
namespace fs = std::filesystem;

namespace {

constexpr std::size_t kMinRecordSamples = 64;
constexpr std::size_t kMinWindowSamples = 16;
constexpr double kStableBand = 0.5;          ///< moving RMS within +-50 % of its median
constexpr double kMovingRmsWindow_s = 0.5;

// ---- options ------------------------------------------------------------------------------

void check_options(const FieldOptions& o) {
  const std::string src = o.input.string();
  auto bad = [&](const std::string& what) { throw FieldError(src + ": " + what); };
  if (o.unit != "m/s2" && o.unit != "g") bad("unit '" + o.unit + "': must be m/s2 or g");
  if (!(std::isfinite(o.lowpass_Hz) && o.lowpass_Hz > 0.0)) {
    bad(fmt::format("lowpass {} Hz: must be > 0", o.lowpass_Hz));
  }
  if (!(std::isfinite(o.highpass_Hz) && o.highpass_Hz > 0.0 && o.highpass_Hz < o.lowpass_Hz)) {
    bad(fmt::format("highpass {} Hz: must be > 0 and below the lowpass ({} Hz)", o.highpass_Hz,
                    o.lowpass_Hz));
  }
  if (o.rate_Hz && !(std::isfinite(*o.rate_Hz) && *o.rate_Hz > 0.0)) {
    bad(fmt::format("rate {} Hz: must be > 0", *o.rate_Hz));
  }
  if (o.window_s && !(std::isfinite(o.window_s->first) && std::isfinite(o.window_s->second) &&
                      o.window_s->first < o.window_s->second)) {
    bad(fmt::format("window {}:{} s: START must be below END", o.window_s->first,
                    o.window_s->second));
  }
  if (o.velocity_m_per_s && !(std::isfinite(*o.velocity_m_per_s) && *o.velocity_m_per_s > 0.0)) {
    bad(fmt::format("velocity {} m/s: must be > 0", *o.velocity_m_per_s));
  }
}

// ---- reading ------------------------------------------------------------------------------

/// The record (field_data's reader), its problems as FieldErrors; then the checks that depend on
/// the filters.
field_data::AccelerometerRecord read_record(const FieldOptions& o) {
  const std::string src = o.input.string();
  field_data::AccelerometerRecordSpec spec;
  spec.time_column = o.time_column;
  spec.channels = o.columns;
  spec.scale_to_m_per_s2 = o.unit == "g" ? kStandardGravity_m_per_s2 : 1.0;
  spec.rate_Hz = o.rate_Hz;
  spec.min_samples = kMinRecordSamples;
  field_data::AccelerometerRecord r;
  try {
    r = field_data::load_accelerometer_record(o.input, spec);
  } catch (const InputError& e) {
    throw FieldError(e.what());
  }
  const std::size_t n = r.time_s.size();
  const double duration = static_cast<double>(n) / r.rate_Hz;
  if (duration < 1.0 / o.highpass_Hz) {
    throw FieldError(fmt::format(
        "{}: record too short: {:.6g} s; need at least 1 / highpass = {:.6g} s", src, duration,
        1.0 / o.highpass_Hz));
  }
  if (o.lowpass_Hz >= 0.5 * r.rate_Hz) {
    throw FieldError(fmt::format("{}: lowpass {} Hz: must be below half the sample rate ({} Hz)",
                                 src, o.lowpass_Hz, 0.5 * r.rate_Hz));
  }
  return r;
}

// ---- filtering and integration ------------------------------------------------------------

/// Smallest m >= n of the form 2^a 3^b 5^c (fast FFT sizes).
std::size_t fft_size(std::size_t n) {
  for (std::size_t m = std::max<std::size_t>(n, 2);; ++m) {
    std::size_t k = m;
    for (std::size_t p : {2u, 3u, 5u}) {
      while (k % p == 0) k /= p;
    }
    if (k == 1) return m;
  }
}

struct Filtered {
  std::vector<double> acceleration;  ///< low- and high-passed, m/s^2
  std::vector<double> displacement;  ///< m
};

Filtered filter_and_integrate(std::vector<double> a, double fs, double f_lp, double f_hp) {
  const std::size_t n = a.size();
  // Least-squares line removed (offset, gravity, slow drift).
  {
    const double nn = static_cast<double>(n);
    const double im = 0.5 * (nn - 1.0);
    double sa = 0.0, sia = 0.0, sii = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double di = static_cast<double>(i) - im;
      sa += a[i];
      sia += di * a[i];
      sii += di * di;
    }
    const double mean = sa / nn, slope = sia / sii;
    for (std::size_t i = 0; i < n; ++i) a[i] -= mean + slope * (static_cast<double>(i) - im);
  }
  // Odd reflection at each end, a(T + s) = -a(T - s): the displacement continues as its point
  // reflection 2 y(T) - y(T - s) (same value and slope, bounded); cosine-tapered to zero.
  const std::size_t p = n - 1;
  const std::size_t m = fft_size(n + 2 * p);
  std::vector<double> ext(m, 0.0);
  for (std::size_t i = 0; i < n; ++i) ext[p + i] = a[i];
  for (std::size_t s = 1; s <= p; ++s) {
    const double w = 0.5 * (1.0 + std::cos(std::numbers::pi * static_cast<double>(s) /
                                           static_cast<double>(p)));
    ext[p - s] = -a[s] * w;
    ext[p + n - 1 + s] = -a[n - 1 - s] * w;
  }
  // Zero-phase filters and double integration in the frequency domain.
  auto X = soil_surrogate::forward_real_fft(ext);
  std::vector<std::complex<double>> A(X.size()), D(X.size());
  const double df = fs / static_cast<double>(m);
  for (std::size_t k = 1; k < X.size(); ++k) {
    const double f = static_cast<double>(k) * df;
    const double gain = 1.0 / (1.0 + std::pow(f / f_lp, 8)) / (1.0 + std::pow(f_hp / f, 8));
    const double w = 2.0 * std::numbers::pi * f;
    A[k] = X[k] * gain;
    D[k] = -A[k] / (w * w);
  }
  const auto acc = soil_surrogate::inverse_real_fft(A, m);
  const auto dis = soil_surrogate::inverse_real_fft(D, m);
  Filtered out;
  out.acceleration.resize(n);
  out.displacement.resize(n);
  const double norm = 1.0 / static_cast<double>(m);  // FFTW is unnormalized
  for (std::size_t i = 0; i < n; ++i) {
    out.acceleration[i] = acc[p + i] * norm;
    out.displacement[i] = dis[p + i] * norm;
  }
  return out;
}

// ---- stable phase -------------------------------------------------------------------------

/// [begin, end) of the longest stretch whose centred moving RMS stays within the band of its
/// median, searched in [guard, n - guard).
std::pair<std::size_t, std::size_t> detect_stable(const std::vector<double>& a, double fs,
                                                  std::size_t guard) {
  const std::size_t n = a.size();
  const std::size_t half = std::max<std::size_t>(
      1, std::min(static_cast<std::size_t>(std::lround(0.5 * kMovingRmsWindow_s * fs)), n / 8));
  std::vector<double> cum(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) cum[i + 1] = cum[i] + a[i] * a[i];
  const std::size_t lo = guard, hi = n - guard;
  std::vector<double> rms(hi - lo);
  for (std::size_t i = lo; i < hi; ++i) {
    const std::size_t a0 = i >= half ? i - half : 0, a1 = std::min(n, i + half + 1);
    rms[i - lo] = std::sqrt((cum[a1] - cum[a0]) / static_cast<double>(a1 - a0));
  }
  std::vector<double> sorted = rms;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
  const double median = sorted[sorted.size() / 2];
  std::size_t best_b = lo, best_len = 0, run_b = lo;
  for (std::size_t i = lo; i <= hi; ++i) {
    const bool ok = i < hi && std::abs(rms[i - lo] - median) <= kStableBand * median;
    if (!ok) {
      if (i - run_b > best_len) {
        best_len = i - run_b;
        best_b = run_b;
      }
      run_b = i + 1;
    }
  }
  return {best_b, best_b + best_len};
}

ChannelMetrics channel_metrics(const std::string& name, const std::vector<double>& y_m,
                               const std::vector<double>& a, std::size_t b, std::size_t e,
                               double fs, std::vector<double>& spectrum_mm,
                               std::vector<double>& frequency_Hz) {
  const std::vector<double> y(y_m.begin() + static_cast<long>(b), y_m.begin() + static_cast<long>(e));
  const Spectrum s = amplitude_spectrum(y, fs);
  const SpectralPeak p = main_peak(s);
  const SpectralPeak hp = hann_interpolated_peak(y, fs);
  ChannelMetrics m;
  m.name = name;
  m.max_amplitude_mm = 1e3 * p.amplitude;
  m.main_frequency_Hz = p.frequency_Hz;
  m.max_amplitude_interp_mm = 1e3 * hp.amplitude;
  m.main_frequency_interp_Hz = hp.frequency_Hz;
  const double cnt = static_cast<double>(e - b);
  const double mean = std::accumulate(a.begin() + static_cast<long>(b), a.begin() + static_cast<long>(e), 0.0) / cnt;
  double s2 = 0.0;
  for (std::size_t i = b; i < e; ++i) s2 += (a[i] - mean) * (a[i] - mean);
  m.frame_acceleration_rms_m_per_s2 = std::sqrt(s2 / cnt);
  spectrum_mm.resize(s.amplitude.size());
  for (std::size_t k = 0; k < s.amplitude.size(); ++k) spectrum_mm[k] = 1e3 * s.amplitude[k];
  frequency_Hz = s.frequency_Hz;
  return m;
}

Json metrics_object(const ChannelMetrics& m, bool with_name) {
  Json j;
  if (with_name) j["channel"] = m.name;
  j["max_amplitude_mm"] = m.max_amplitude_mm;
  j["main_frequency_Hz"] = m.main_frequency_Hz;
  j["max_amplitude_interp_mm"] = m.max_amplitude_interp_mm;
  j["main_frequency_interp_Hz"] = m.main_frequency_interp_Hz;
  j["frame_acceleration_rms_m_per_s2"] = m.frame_acceleration_rms_m_per_s2;
  return j;
}

constexpr const char* kProcessing =
    "least-squares line removed; odd-reflected cosine-tapered extension at both ends; "
    "zero-phase FFT-domain filters L(f) = 1/(1+(f/lowpass)^8) and H(f) = 1/(1+(highpass/f)^8) "
    "(4th-order Butterworth magnitude applied forward and backward); displacement "
    "D(f) = -A(f) L H / (2 pi f)^2 (amplitudes x0.5 at the highpass, x0.996 at twice it)";

}  // namespace

// ---- ntsu field ---------------------------------------------------------------------------

FieldResult process_field(const FieldOptions& o) {
  check_options(o);
  field_data::AccelerometerRecord rec = read_record(o);
  const std::string src = o.input.string();
  const std::size_t n = rec.time_s.size();
  const double fs = rec.rate_Hz, dt = 1.0 / fs;

  FieldResult r;
  r.options = o;
  r.sample_rate_Hz = fs;
  r.rate_source = rec.rate_source;
  r.channels = rec.channels;
  r.time_s = rec.time_s;

  // Each channel, then the mean channel (the processing is linear: the mean of the filtered
  // channels is the filtered mean).
  std::vector<std::vector<double>> acc;
  const std::size_t nc = rec.channels.size();
  std::vector<double> mean_d(n, 0.0), mean_a(n, 0.0);
  for (std::size_t c = 0; c < nc; ++c) {
    Filtered f = filter_and_integrate(std::move(rec.acceleration_m_per_s2[c]), fs, o.lowpass_Hz, o.highpass_Hz);
    for (std::size_t i = 0; i < n; ++i) {
      mean_d[i] += f.displacement[i] / static_cast<double>(nc);
      mean_a[i] += f.acceleration[i] / static_cast<double>(nc);
    }
    r.displacement_m.push_back(std::move(f.displacement));
    acc.push_back(std::move(f.acceleration));
  }
  r.displacement_m.push_back(std::move(mean_d));
  acc.push_back(std::move(mean_a));

  // Stable phase: samples start <= t < end.
  const double t0 = rec.time_s.front(), t1 = rec.time_s.back() + dt;
  if (o.window_s) {
    const auto [ws, we] = *o.window_s;
    if (ws < t0 - 0.5 * dt || we > t1 + 0.5 * dt) {
      throw FieldError(fmt::format("{}: window {}:{} s lies outside the record ({:.6g} to {:.6g} s)",
                                   src, ws, we, t0, t1));
    }
    std::size_t b = 0;
    while (b < n && rec.time_s[b] < ws - 1e-9) ++b;
    std::size_t e = n;
    while (e > b && rec.time_s[e - 1] > we - 0.5 * dt) --e;
    r.window_begin = b;
    r.window_end = e;
    r.window_start_s = ws;
    r.window_end_s = we;
  } else {
    const double guard_s = std::min(0.5 / o.highpass_Hz, 0.1 * (t1 - t0));
    const auto guard = static_cast<std::size_t>(std::lround(guard_s * fs));
    const auto [b, e] = detect_stable(acc.back(), fs, guard);
    r.window_begin = b;
    r.window_end = e;
    r.window_detected = true;
    if (e > b) {
      r.window_start_s = rec.time_s[b];
      r.window_end_s = rec.time_s[e - 1] + dt;
    }
  }
  const std::size_t nw = r.window_end - r.window_begin;
  if (nw < kMinWindowSamples) {
    throw FieldError(fmt::format(
        "{}: {} too short: {} samples (need at least {}){}", src,
        r.window_detected ? "detected stable phase" : "window", nw, kMinWindowSamples,
        r.window_detected ? "; give the window as START:END" : ""));
  }
  r.window_length_s = static_cast<double>(nw) / fs;
  r.frequency_resolution_Hz = fs / static_cast<double>(nw);

  // Metrics per channel and of the mean channel; displacement with the window mean removed.
  for (std::size_t c = 0; c <= nc; ++c) {
    std::vector<double> spec;
    r.metrics.push_back(channel_metrics(c < nc ? rec.channels[c] : "mean", r.displacement_m[c],
                                        acc[c], r.window_begin, r.window_end, fs, spec,
                                        r.spectrum_frequency_Hz));
    r.spectrum_mm.push_back(std::move(spec));
    auto& d = r.displacement_m[c];
    const double mean = std::accumulate(d.begin() + static_cast<long>(r.window_begin),
                                        d.begin() + static_cast<long>(r.window_end), 0.0) /
                        static_cast<double>(nw);
    for (double& v : d) v -= mean;
  }
  return r;
}

Json field_json(const FieldResult& r) {
  const FieldOptions& o = r.options;
  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "field";
  Json in;
  in["input"] = o.input.string();
  in["time_column"] = r.rate_source == "rate given" ? Json(nullptr) : Json(o.time_column);
  in["rate_Hz"] = o.rate_Hz ? Json(*o.rate_Hz) : Json(nullptr);
  in["sample_rate_Hz"] = r.sample_rate_Hz;
  in["rate_source"] = r.rate_source;
  in["columns"] = r.channels;
  in["unit"] = o.unit;
  in["lowpass_Hz"] = o.lowpass_Hz;
  in["highpass_Hz"] = o.highpass_Hz;
  in["window_s"] = o.window_s ? Json::array({o.window_s->first, o.window_s->second}) : Json("detect");
  in["velocity_m_per_s"] = o.velocity_m_per_s ? Json(*o.velocity_m_per_s) : Json(nullptr);
  in["samples"] = r.time_s.size();
  in["processing"] = kProcessing;
  j["inputs"] = in;
  j["window"] = {{"start_s", r.window_start_s},
                 {"end_s", r.window_end_s},
                 {"samples", r.window_end - r.window_begin},
                 {"detected", r.window_detected},
                 {"method", r.window_detected
                                ? "longest stretch where the 0.5 s moving RMS of the mean "
                                  "channel's filtered acceleration stays within +-50 % of its "
                                  "median, away from the record's ends"
                                : "given (samples start <= t < end)"}};
  const Json mean = metrics_object(r.mean(), false);
  for (const auto& [k, v] : mean.items()) j[k] = v;
  j["window_length_s"] = r.window_length_s;
  j["frequency_resolution_Hz"] = r.frequency_resolution_Hz;
  j["channels"] = Json::array();
  for (const auto& m : r.metrics) j["channels"].push_back(metrics_object(m, true));
  return j;
}

namespace {

std::string field_provenance(const FieldResult& r) {
  return fmt::format("# ntsu {} field; input {}\n# {}\n# window {:.6g}:{:.6g} s ({})\n",
                     ntsu_version(), r.options.input.string(), kProcessing, r.window_start_s,
                     r.window_end_s, r.window_detected ? "detected" : "given");
}

std::string displacement_csv(const FieldResult& r) {
  std::string out = field_provenance(r);
  out += "time_s";
  for (const auto& c : r.channels) out += "," + c + "_mm";
  out += ",mean_mm,in_window\n";
  for (std::size_t i = 0; i < r.time_s.size(); ++i) {
    fmt::format_to(std::back_inserter(out), "{:.10g}", r.time_s[i]);
    for (const auto& d : r.displacement_m) fmt::format_to(std::back_inserter(out), ",{:.8g}", 1e3 * d[i]);
    out += (i >= r.window_begin && i < r.window_end) ? ",1\n" : ",0\n";
  }
  return out;
}

std::string spectrum_csv(const FieldResult& r) {
  std::string out = field_provenance(r);
  out += "frequency_Hz";
  for (const auto& c : r.channels) out += "," + c + "_mm";
  out += ",mean_mm\n";
  for (std::size_t k = 0; k < r.spectrum_frequency_Hz.size(); ++k) {
    fmt::format_to(std::back_inserter(out), "{:.10g}", r.spectrum_frequency_Hz[k]);
    for (const auto& s : r.spectrum_mm) fmt::format_to(std::back_inserter(out), ",{:.8g}", s[k]);
    out += '\n';
  }
  return out;
}

}  // namespace

std::string run_field(const FieldOptions& o) {
  check_output_directory(o.out_dir);
  const FieldResult r = process_field(o);
  write_files_atomically(o.out_dir, {{"field.json", field_json(r).dump(2) + "\n"},
                                     {"displacement.csv", displacement_csv(r)},
                                     {"spectrum.csv", spectrum_csv(r)}});
  std::string s = fmt::format(
      "{}: {} samples at {:g} Hz ({}), {} channel(s); stable phase {:.6g}:{:.6g} s ({}, {:.4g} s, "
      "resolution {:.4g} Hz)\n",
      o.input.string(), r.time_s.size(), r.sample_rate_Hz, r.rate_source, r.channels.size(),
      r.window_start_s, r.window_end_s, r.window_detected ? "detected" : "given",
      r.window_length_s, r.frequency_resolution_Hz);
  s += fmt::format("{:<16} {:>18} {:>18} {:>14}\n", "channel", "max_amplitude_mm",
                   "main_frequency_Hz", "acc_rms_m/s2");
  for (const auto& m : r.metrics) {
    s += fmt::format("{:<16} {:>18.4f} {:>18.4f} {:>14.4f}\n", m.name, m.max_amplitude_mm,
                     m.main_frequency_Hz, m.frame_acceleration_rms_m_per_s2);
  }
  s += "wrote " + (o.out_dir / "field.json").string() + ", displacement.csv, spectrum.csv\n";
  return s;
}

// ---- ntsu validate ------------------------------------------------------------------------

namespace {

struct Side {
  std::string source;
  std::optional<double> velocity_m_per_s;
  double max_amplitude_mm = 0.0, main_frequency_Hz = 0.0;
};

/// The text of an input file; its problem as a FieldError naming it.
std::string read_input(const fs::path& file) {
  try {
    return field_data::read_text_file(file);
  } catch (const InputError& e) {
    throw FieldError(e.what());
  }
}

Json read_json_file(const fs::path& file) {
  const std::string text = read_input(file);
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    throw FieldError(file.string() + ": not valid JSON: " + e.what());
  }
}

Side side_from_json(const Json& j, const std::string& source) {
  Side s;
  s.source = source;
  for (const char* key : {"max_amplitude_mm", "main_frequency_Hz"}) {
    if (!j.contains(key) || !j[key].is_number()) {
      throw FieldError(source + ": no numeric key '" + key + "'");
    }
  }
  s.max_amplitude_mm = j["max_amplitude_mm"].get<double>();
  s.main_frequency_Hz = j["main_frequency_Hz"].get<double>();
  if (j.contains("inputs") && j["inputs"].is_object() && j["inputs"].contains("velocity_m_per_s") &&
      j["inputs"]["velocity_m_per_s"].is_number()) {
    s.velocity_m_per_s = j["inputs"]["velocity_m_per_s"].get<double>();
  }
  return s;
}

Side read_measured(const fs::path& p) {
  if (p.extension() == ".csv") {
    FieldOptions o;
    o.input = p;
    return side_from_json(field_json(process_field(o)), p.string());
  }
  return side_from_json(read_json_file(p), p.string());
}

Side read_simulated(const fs::path& p) {
  const fs::path file = fs::is_directory(p) ? p / "summary.json" : p;
  Side s = side_from_json(read_json_file(file), file.string());
  if (!s.velocity_m_per_s) throw FieldError(file.string() + ": no numeric key 'inputs.velocity_m_per_s'");
  return s;
}

struct StudyFigures {
  double band_low_Hz = 4.0, band_high_Hz = 10.0;
  std::vector<std::pair<double, double>> speeds;  ///< velocity m/s, amplitude error mm
};

StudyFigures read_field_test(const fs::path& file) {
  toml::table t;
  try {
    t = toml::parse(read_input(file), file.string());
  } catch (const toml::parse_error& e) {
    throw FieldError(fmt::format("{}:{}: {}", file.string(), e.source().begin.line, e.description()));
  }
  StudyFigures f;
  const auto lo = t["record"]["frequency_band_Hz"][0].value<double>();
  const auto hi = t["record"]["frequency_band_Hz"][1].value<double>();
  if (!lo || !hi) throw FieldError(file.string() + ": no key 'record.frequency_band_Hz = [low, high]'");
  f.band_low_Hz = *lo;
  f.band_high_Hz = *hi;
  const toml::array* speeds = t["speed"].as_array();
  if (!speeds || speeds->empty()) throw FieldError(file.string() + ": no [[speed]] tables");
  for (const auto& node : *speeds) {
    const toml::table* s = node.as_table();
    const auto v = s ? (*s)["velocity_m_per_s"].value<double>() : std::nullopt;
    const auto e = s ? (*s)["amplitude_error_mm"].value<double>() : std::nullopt;
    if (!v || !e) {
      throw FieldError(fmt::format("{}:{}: [[speed]] needs velocity_m_per_s and amplitude_error_mm",
                                   file.string(), node.source().begin.line));
    }
    f.speeds.emplace_back(*v, *e);
  }
  return f;
}

std::string speed_list(const std::vector<double>& v) {
  std::string s;
  for (double x : v) s += (s.empty() ? "" : ", ") + fmt::format("{:g}", x);
  return s + " m/s";
}

std::string opt_cell(const std::optional<double>& v) { return v ? fmt::format("{:.6g}", *v) : ""; }
std::string opt_cell(const std::optional<bool>& v) { return v ? (*v ? "yes" : "no") : ""; }
Json opt_json(const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); }
Json opt_json(const std::optional<bool>& v) { return v ? Json(*v) : Json(nullptr); }

}  // namespace

Validation validate(const ValidateOptions& o) {
  if (o.sim_dirs.empty()) throw FieldError("validate: no simulation given (an ntsu simulate output directory)");
  const fs::path ft = o.field_test.empty()
                          ? fs::path(NTSU_SOURCE_DIR) / "field_data" / "reference" / "field_test.toml"
                          : o.field_test;
  const StudyFigures study = read_field_test(ft);
  Validation v;
  v.band_low_Hz = study.band_low_Hz;
  v.band_high_Hz = study.band_high_Hz;
  v.mode = o.field.empty() ? "study figures" : "field records";
  auto in_band = [&](double f) { return f >= v.band_low_Hz && f <= v.band_high_Hz; };
  auto study_error = [&](double vel) -> std::optional<double> {
    for (const auto& [sv, e] : study.speeds) {
      if (std::abs(sv - vel) <= o.velocity_tolerance_m_per_s) return e;
    }
    return std::nullopt;
  };

  std::vector<Side> measured;
  for (const auto& p : o.field) measured.push_back(read_measured(p));

  for (const auto& p : o.sim_dirs) {
    const Side sim = read_simulated(p);
    const double vel = *sim.velocity_m_per_s;
    ValidationRow row;
    row.velocity_m_per_s = vel;
    row.simulated_max_amplitude_mm = sim.max_amplitude_mm;
    row.simulated_main_frequency_Hz = sim.main_frequency_Hz;
    row.simulated_in_band = in_band(sim.main_frequency_Hz);
    row.simulated_source = sim.source;
    row.study_amplitude_error_mm = study_error(vel);
    if (measured.empty()) {
      if (!row.study_amplitude_error_mm) {
        std::vector<double> sv;
        for (const auto& s : study.speeds) sv.push_back(s.first);
        throw FieldError(fmt::format("{}: velocity {:g} m/s matches none of the study's speeds ({})",
                                     sim.source, vel, speed_list(sv)));
      }
      row.measured_source = ft.string();
    } else {
      const Side* m = nullptr;
      for (const auto& s : measured) {
        if (s.velocity_m_per_s && std::abs(*s.velocity_m_per_s - vel) <= o.velocity_tolerance_m_per_s) m = &s;
      }
      if (!m && measured.size() == 1 && o.sim_dirs.size() == 1 && !measured[0].velocity_m_per_s) {
        m = &measured[0];  // one record without a velocity, one simulation: paired
      }
      if (!m) {
        std::vector<double> sv;
        for (const auto& s : measured) if (s.velocity_m_per_s) sv.push_back(*s.velocity_m_per_s);
        throw FieldError(fmt::format(
            "{}: velocity {:g} m/s matches no field record (records at {}; a record's velocity is "
            "its inputs.velocity_m_per_s)",
            sim.source, vel, sv.empty() ? std::string("no velocity") : speed_list(sv)));
      }
      row.measured_max_amplitude_mm = m->max_amplitude_mm;
      row.measured_main_frequency_Hz = m->main_frequency_Hz;
      row.amplitude_error_mm = std::abs(sim.max_amplitude_mm - m->max_amplitude_mm);
      row.measured_in_band = in_band(m->main_frequency_Hz);
      row.both_in_band = *row.measured_in_band && row.simulated_in_band;
      row.measured_source = m->source;
    }
    v.rows.push_back(std::move(row));
  }
  std::stable_sort(v.rows.begin(), v.rows.end(), [](const ValidationRow& a, const ValidationRow& b) {
    return a.velocity_m_per_s < b.velocity_m_per_s;
  });
  return v;
}

Json validation_json(const Validation& v, const ValidateOptions& o) {
  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "validate";
  Json in;
  in["field"] = Json::array();
  for (const auto& p : o.field) in["field"].push_back(p.string());
  in["sim"] = Json::array();
  for (const auto& p : o.sim_dirs) in["sim"].push_back(p.string());
  in["velocity_tolerance_m_per_s"] = o.velocity_tolerance_m_per_s;
  j["inputs"] = in;
  j["mode"] = v.mode;
  j["frequency_band_Hz"] = {v.band_low_Hz, v.band_high_Hz};
  if (v.mode == "study figures") {
    j["note"] = "the study publishes only the amplitude errors |simulated - measured| and that both "
                "main frequencies lie in the band; the simulated values are reported against them";
  }
  j["rows"] = Json::array();
  for (const auto& r : v.rows) {
    j["rows"].push_back({{"velocity_m_per_s", r.velocity_m_per_s},
                         {"measured_max_amplitude_mm", opt_json(r.measured_max_amplitude_mm)},
                         {"simulated_max_amplitude_mm", r.simulated_max_amplitude_mm},
                         {"amplitude_error_mm", opt_json(r.amplitude_error_mm)},
                         {"study_amplitude_error_mm", opt_json(r.study_amplitude_error_mm)},
                         {"measured_main_frequency_Hz", opt_json(r.measured_main_frequency_Hz)},
                         {"simulated_main_frequency_Hz", r.simulated_main_frequency_Hz},
                         {"measured_in_band", opt_json(r.measured_in_band)},
                         {"simulated_in_band", r.simulated_in_band},
                         {"both_in_band", opt_json(r.both_in_band)},
                         {"measured_source", r.measured_source},
                         {"simulated_source", r.simulated_source}});
  }
  return j;
}

std::string run_validate(const ValidateOptions& o) {
  check_output_directory(o.out_dir);
  const Validation v = validate(o);
  std::string csv =
      fmt::format("# ntsu {} validate; mode {}; band {:g}-{:g} Hz\n", ntsu_version(), v.mode,
                  v.band_low_Hz, v.band_high_Hz);
  csv += "velocity_m_per_s,measured_max_amplitude_mm,simulated_max_amplitude_mm,amplitude_error_mm,"
         "study_amplitude_error_mm,measured_main_frequency_Hz,simulated_main_frequency_Hz,"
         "measured_in_band,simulated_in_band,both_in_band,measured_source,simulated_source\n";
  std::string text = fmt::format("validation against {} (main-frequency band {:g}-{:g} Hz)\n",
                                 v.mode, v.band_low_Hz, v.band_high_Hz);
  text += fmt::format("{:>8} {:>12} {:>12} {:>10} {:>12} {:>10} {:>10} {:>8}\n", "v m/s",
                      "meas amp mm", "sim amp mm", "error mm", "study err mm", "meas f Hz",
                      "sim f Hz", "in band");
  for (const auto& r : v.rows) {
    csv += fmt::format("{:.6g},{},{:.6g},{},{},{},{:.6g},{},{},{},\"{}\",\"{}\"\n",
                       r.velocity_m_per_s, opt_cell(r.measured_max_amplitude_mm),
                       r.simulated_max_amplitude_mm, opt_cell(r.amplitude_error_mm),
                       opt_cell(r.study_amplitude_error_mm), opt_cell(r.measured_main_frequency_Hz),
                       r.simulated_main_frequency_Hz, opt_cell(r.measured_in_band),
                       r.simulated_in_band ? "yes" : "no", opt_cell(r.both_in_band),
                       r.measured_source, r.simulated_source);
    auto dash = [](const std::string& s) { return s.empty() ? std::string("-") : s; };
    const std::string band = r.both_in_band ? (*r.both_in_band ? "both" : "no")
                                            : (r.simulated_in_band ? "sim" : "no");
    text += fmt::format("{:>8.3g} {:>12} {:>12.4g} {:>10} {:>12} {:>10} {:>10.4g} {:>8}\n",
                        r.velocity_m_per_s, dash(opt_cell(r.measured_max_amplitude_mm)),
                        r.simulated_max_amplitude_mm, dash(opt_cell(r.amplitude_error_mm)),
                        dash(opt_cell(r.study_amplitude_error_mm)),
                        dash(opt_cell(r.measured_main_frequency_Hz)), r.simulated_main_frequency_Hz,
                        band);
  }
  write_files_atomically(o.out_dir, {{"validation.csv", csv},
                                     {"validation.json", validation_json(v, o).dump(2) + "\n"}});
  text += "wrote " + (o.out_dir / "validation.csv").string() + ", validation.json\n";
  return text;
}

}  // namespace ntsu::studies
