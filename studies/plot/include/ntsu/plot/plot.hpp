#pragma once
/// `ntsu plot DIR`: draws what a run, a sweep, a cone test or a field record left in DIR, with
/// gnuplot (run as a child process), every plot as PNG (terminal pngcairo) and SVG (terminal svg).
///
/// The kind is detected from the files present, first match wins:
///   sweep   DIR/results.csv (ntsu doe; DIR/rsm.json optional: factor and response names)
///   run     DIR/timeseries.csv + DIR/summary.json (ntsu simulate; DIR/events.csv optional)
///   cone    DIR/cone_index.csv (depth_mm, ci_MPa, optional ci_smoothed_MPa and soil columns)
///   field   DIR/displacement.csv and/or DIR/spectrum.csv (ntsu field; DIR/field.json optional)
///   validation DIR/validation.json (ntsu validate)
///   sensitivity DIR/sensitivity.json (ntsu sensitivity)
///
/// Plots, DIR/plots/<name>.png and .svg (or out_dir/<name>.*):
///   run    frame_displacement   frame y [mm] over time, stable window [settle, duration) shaded
///          spectrum             FFT amplitude spectrum of frame y over the stable window
///                               (metrics.hpp amplitude_spectrum), main peak labelled
///          arm_contact          arm angle [deg] and handle contact force [N] over time, impacts
///                               (events.csv, event == arm_reaches_handle) marked
///   sweep  main_effects_<Y>     per response Y: mean of Y at each level of each factor (one panel
///                               per factor), simulated and reference
///          contour_<Y>_<A>_<B>  per response and factor pair: the full quadratic fitted to the ok
///                               runs (rsm.hpp fit_rsm), the other factors at their centre (coded 0)
///          simulated_vs_reference_<Y>  simulated Y against the reference Y of the same test with
///                               the 1:1 line (without reference rows: RSM fit against simulated)
///   cone   cone_index           cone index [MPa] against depth [mm], raw and smoothed, the
///                               summary's ci_<d>mm_MPa readings and the study's reference levels
///                               0.12 / 0.18 / 0.25 MPa
///   sensitivity sensitivity_<Y>  per response Y: first-order and total Sobol indices per factor,
///                               as bars with their bootstrap intervals; a Morris screening:
///                               mu* (ranked, with its interval) and sigma per factor as bars
///          morris_<Y>           Morris: the mu*-sigma plane, factors labelled, sigma/mu* = 0.1,
///                               0.5, 1 drawn
///   field  field_displacement   displacement [mm] per channel over time, window shaded
///          field_spectrum       amplitude spectrum [mm] per channel, main peaks labelled
///
/// Sweep reference values: options.reference (a CSV with a `test` column and the response columns),
/// else field_data/reference/doe_results_calibration.csv through the checksum-verified manifest;
/// when neither can be read the sweep plots are drawn without reference (said in summary_text).
/// A given options.reference that cannot be read is bad input for every kind of DIR (it is used by
/// sweeps only).
///
/// Nothing is written unless every plot succeeded: the images are rendered beside their final
/// names and renamed at the end; the temporary gnuplot scripts (inline data blocks) and stderr
/// captures are removed in every case; an output directory created by the call is removed again
/// on failure. Other files in the output directory are left alone.

#include "ntsu/errors.hpp"
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace ntsu::studies {

/// gnuplot failed: it could not be started, exited with an error on a script ntsu wrote, or wrote
/// no image (a ComputeError, exit code 3). Only gnuplot's failures are PlotErrors: a problem with
/// what DIR holds is bad input (InputError, exit code 2).
class PlotError : public ComputeError {
 public:
  using ComputeError::ComputeError;
};

/// gnuplot is not installed (not on PATH, or NTSU_GNUPLOT / PlotOptions::gnuplot names no
/// executable). The message names gnuplot and `apt-get install gnuplot-nox`.
class GnuplotNotFound : public InputError {
 public:
  using InputError::InputError;
};

/// The output directory cannot be created or written (exit code 4).
class PlotOutputError : public OutputError {
 public:
  using OutputError::OutputError;
};

struct PlotOptions {
  std::filesystem::path dir;      ///< what a command left: a run, sweep, cone test or field record
  std::filesystem::path out_dir;  ///< empty: dir / "plots"
  /// gnuplot program: a name looked up on PATH or a path. Empty: $NTSU_GNUPLOT when set, else
  /// "gnuplot".
  std::string gnuplot;
  std::optional<std::filesystem::path> reference;  ///< sweep reference table (see above)
};

struct PlotReport {
  std::string kind;                         ///< "run", "sweep", "cone" or "field"
  std::vector<std::filesystem::path> files;  ///< every file written (.png and .svg)
  std::string summary_text;                 ///< short human summary: kind, plots, notes
};

/// The kind of DIR ("run", "sweep", "cone", "field"), or empty when nothing plottable is there.
[[nodiscard]] std::string detect_plot_kind(const std::filesystem::path& dir);

/// The gnuplot executable that `program` (as PlotOptions::gnuplot) resolves to.
/// Throws GnuplotNotFound.
[[nodiscard]] std::filesystem::path find_gnuplot(const std::string& program);

/// Reads DIR, draws every plot of its kind. Throws
///   InputError       (exit 2) DIR missing or with nothing to plot, or a problem with what it holds:
///                    a file that cannot be read, invalid JSON, a missing JSON key or column, a cell
///                    that is not a number (TableError), fewer than 4 samples, no rows, no ok run,
///                    a response surface that cannot be fitted (RsmError);
///   GnuplotNotFound  (exit 2) checked before anything is written;
///   PlotError        (exit 3) gnuplot failing or writing no image;
///   PlotOutputError  (exit 4) the output directory or a file in it cannot be written.
/// Content is read, and gnuplot found, before anything is written.
[[nodiscard]] PlotReport run_plot(const PlotOptions& options);

}  // namespace ntsu::studies
