#include "ntsu/errors.hpp"
#include "ntsu/plot/plot.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fmt/format.h>
#include <gsl/gsl_cdf.h>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <system_error>
#include <utility>

#include "ntsu/field_data/files.hpp"
#include "ntsu/field_data/reference_data.hpp"
#include "ntsu/run/channels.hpp"
#include "ntsu/run/metrics.hpp"
#include "ntsu/run/run.hpp"
#include "ntsu/rsm/rsm.hpp"
#include "ntsu/field_data/table.hpp"
#include "ntsu/support/process.hpp"


namespace ntsu::studies {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

// ---------------------------------------------------------------------------------------------
// gnuplot script pieces

/// One plot: inline data blocks, then the commands that draw it (run once per terminal).
struct PlotJob {
  std::string name;
  std::string data;      ///< "$name << EOD ... EOD" blocks
  std::string commands;  ///< settings and plot / splot / multiplot
  int width = 900;
  int height = 560;
};

/// A gnuplot single-quoted string ('' is one quote inside).
std::string gq(std::string_view s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "''";
    else if (c == '\n') out += ' ';
    else out += c;
  }
  return out + "'";
}

std::string num(double v) {
  if (!std::isfinite(v)) return "NaN";
  return fmt::format("{:.9g}", v);
}

/// A data block of rows; an empty row is a blank line (splot grid separator).
std::string block(std::string_view name, const std::vector<std::vector<double>>& rows) {
  std::string out = fmt::format("${} << EOD\n", name);
  for (const auto& r : rows) {
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (i) out += ' ';
      out += num(r[i]);
    }
    out += '\n';
  }
  return out + "EOD\n";
}

/// Columns of equal length as a data block, every `stride`-th row.
std::string columns_block(std::string_view name, const std::vector<const std::vector<double>*>& cols,
                          std::size_t stride = 1) {
  std::vector<std::vector<double>> rows;
  const std::size_t n = cols.empty() ? 0 : cols.front()->size();
  for (std::size_t i = 0; i < n; i += std::max<std::size_t>(stride, 1)) {
    std::vector<double> r;
    for (const auto* c : cols) r.push_back((*c)[i]);
    rows.push_back(std::move(r));
  }
  return block(name, rows);
}

/// At most ~20000 points per curve.
std::size_t stride_for(std::size_t n) { return std::max<std::size_t>(1, n / 20000 + 1); }

const char* kCommon =
    "set grid lc rgb '#d8d8d8'\n"
    "set key box opaque\n"
    "set border lw 1\n";

/// "working_velocity_m_per_s" -> "working velocity [m/s]".
std::string axis_label(const std::string& column) {
  static const std::vector<std::pair<std::string, std::string>> units = {
      {"_m_per_s2", "m/s^2"}, {"_m_per_s", "m/s"}, {"_N_per_mm", "N/mm"}, {"_MPa", "MPa"},
      {"_mm", "mm"},          {"_Hz", "Hz"},       {"_deg", "deg"},       {"_N", "N"},
      {"_s", "s"},            {"_percent", "%"}};
  std::string base = column, unit;
  for (const auto& [suffix, u] : units) {
    if (base.size() > suffix.size() && base.ends_with(suffix)) {
      base.resize(base.size() - suffix.size());
      unit = u;
      break;
    }
  }
  std::replace(base.begin(), base.end(), '_', ' ');
  return unit.empty() ? base : base + " [" + unit + "]";
}

/// The column name without its unit suffix, spaces for underscores ("seeding intensity").
std::string quantity(const std::string& column) {
  const std::string l = axis_label(column);
  const auto p = l.find(" [");
  return p == std::string::npos ? l : l.substr(0, p);
}

// ---------------------------------------------------------------------------------------------
// files of DIR

Json read_json(const fs::path& file) {
  const std::string text = field_data::read_text_file(file, "JSON file");
  try {
    return Json::parse(text);
  } catch (const Json::exception& e) {
    throw InputError(file.string() + ": not valid JSON (" + e.what() + ")");
  }
}

double json_number(const Json& j, std::initializer_list<const char*> path, const fs::path& file) {
  const Json* p = &j;
  std::string where;
  for (const char* k : path) {
    where += where.empty() ? k : std::string(".") + k;
    if (!p->is_object() || !p->contains(k)) throw InputError(file.string() + ": no key '" + where + "'");
    p = &(*p)[k];
  }
  if (!p->is_number()) throw InputError(file.string() + ": key '" + where + "' is not a number");
  return p->get<double>();
}

std::vector<double> column_or_throw(const Table& t, const std::string& c) {
  if (!t.has_column(c)) throw InputError(t.source() + ": no column '" + c + "' (columns: " + t.column_list() + ")");
  return t.numeric(c);
}

// ---------------------------------------------------------------------------------------------
// a run (ntsu simulate)

struct Plan {
  std::vector<PlotJob> jobs;
  std::vector<std::string> notes;
};

Plan plan_run(const fs::path& dir) {
  Plan plan;
  const fs::path summary_file = dir / "summary.json";
  const Json summary = read_json(summary_file);
  const double settle = json_number(summary, {"inputs", "settle_s"}, summary_file);
  const double duration = json_number(summary, {"inputs", "duration_s"}, summary_file);

  const Table ts = Table::read_csv(dir / "timeseries.csv");
  // The channels, by the run's channel table (their columns and labels are the table's).
  const Channel& frame_y = channel_of(&TimeSeries::frame_y_m);
  const Channel& arm_angle = channel_of(&TimeSeries::arm_angle_rad);
  const Channel& handle_force = channel_of(&TimeSeries::handle_force_N);
  const std::vector<double> t = column_or_throw(ts, "time_s");
  const std::vector<double> y = column_or_throw(ts, std::string(frame_y.column));
  const std::vector<double> arm = column_or_throw(ts, std::string(arm_angle.column));
  const std::vector<double> force = column_or_throw(ts, std::string(handle_force.column));
  if (t.size() < 4) throw InputError(ts.source() + ": fewer than 4 samples");
  const std::size_t stride = stride_for(t.size());

  // Frame displacement with the stable window shaded.
  {
    PlotJob j;
    j.name = "frame_displacement";
    j.data = columns_block("ts", {&t, &y}, stride);
    j.commands = std::string(kCommon) +
                 fmt::format("set title 'Frame vertical displacement'\n"
                             "set xlabel 'time [s]'\nset ylabel {3}\n"
                             "set object 1 rect from {0}, graph 0 to {1}, graph 1 behind "
                             "fc rgb '#cfe0f3' fs solid 0.6 noborder\n"
                             "set key top right\n"
                             "plot NaN with boxes fs solid 0.6 fc rgb '#cfe0f3' title {2}, "
                             "$ts using 1:2 with lines lw 1.5 lc rgb '#1f4e9c' title 'frame y'\n",
                             num(settle), num(duration),
                             gq(fmt::format("stable window [{:g}, {:g}) s", settle, duration)), gq(axis_label(frame_y)));
    plan.jobs.push_back(std::move(j));
  }

  // Amplitude spectrum of frame y over the stable window.
  {
    std::vector<double> window;
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (t[i] >= settle - 1e-9 && t[i] < duration - 1e-9) window.push_back(y[i]);
    }
    double fs_Hz = 0.0;
    if (summary.contains("inputs") && summary["inputs"].contains("sample_rate_Hz") &&
        summary["inputs"]["sample_rate_Hz"].is_number()) {
      fs_Hz = summary["inputs"]["sample_rate_Hz"].get<double>();
    } else {
      fs_Hz = static_cast<double>(t.size() - 1) / (t.back() - t.front());
    }
    if (window.size() < 4) throw InputError(ts.source() + ": fewer than 4 samples in the stable window");
    const Spectrum s = amplitude_spectrum(window, fs_Hz);
    const SpectralPeak p = main_peak(s);
    const double f_max = std::min(50.0, fs_Hz / 2.0);
    std::vector<std::vector<double>> rows;
    for (std::size_t k = 0; k < s.frequency_Hz.size() && s.frequency_Hz[k] <= f_max; ++k) {
      rows.push_back({s.frequency_Hz[k], s.amplitude[k]});
    }
    PlotJob j;
    j.name = "spectrum";
    j.data = block("sp", rows) + block("pk", {{p.frequency_Hz, p.amplitude}});
    j.commands = std::string(kCommon) +
                 fmt::format("set title {0}\n"
                             "set xlabel 'frequency [Hz]'\nset ylabel 'amplitude of frame y [mm]'\n"
                             "set xrange [0:{1}]\nset yrange [0:*]\nset offsets 0, 0, graph 0.12, 0\n"
                             "set label 1 {2} at {3}, {4} point pt 7 ps 1.4 lc rgb '#c0392b' offset 1.5, 0.8\n"
                             "plot $sp using 1:2 with linespoints pt 7 ps 0.5 lw 1.5 lc rgb '#1f4e9c' title {5}, "
                             "$pk using 1:2 with points pt 6 ps 2.2 lw 2 lc rgb '#c0392b' title 'main peak'\n",
                             gq(fmt::format("Amplitude spectrum of frame displacement, stable window "
                                            "[{:g}, {:g}) s",
                                            settle, duration)),
                             num(f_max),
                             gq(fmt::format("main peak {:.2f} mm at {:.2f} Hz", p.amplitude, p.frequency_Hz)),
                             num(p.frequency_Hz), num(p.amplitude),
                             gq(fmt::format("FFT amplitude ({:g} Hz resolution)", s.resolution_Hz)));
    plan.jobs.push_back(std::move(j));
    plan.notes.push_back(fmt::format("main peak {:.3f} mm at {:.3f} Hz", p.amplitude, p.frequency_Hz));
  }

  // Arm angle and handle contact force, impacts marked.
  {
    std::vector<std::vector<double>> impacts;
    const fs::path events_file = dir / "events.csv";
    if (fs::exists(events_file)) {
      const Table ev = Table::read_csv(events_file);
      const std::vector<double> et = column_or_throw(ev, "time_s");
      if (!ev.has_column("event")) throw InputError(ev.source() + ": no column 'event'");
      const std::vector<std::string> name = ev.text("event");
      const bool has_angle = ev.has_column("arm_angle_deg");
      const std::vector<double> ea = has_angle ? ev.numeric("arm_angle_deg") : std::vector<double>{};
      for (std::size_t i = 0; i < et.size(); ++i) {
        if (name[i] != "arm_reaches_handle") continue;
        double a = 0.0;
        if (has_angle) {
          a = ea[i];
        } else {  // the sample nearest the event
          const auto it = std::lower_bound(t.begin(), t.end(), et[i]);
          a = arm[static_cast<std::size_t>(std::min<std::ptrdiff_t>(it - t.begin(), static_cast<std::ptrdiff_t>(t.size()) - 1))];
        }
        impacts.push_back({et[i], a});
      }
    } else {
      plan.notes.push_back("no events.csv: impacts not marked");
    }
    PlotJob j;
    j.name = "arm_contact";
    j.data = columns_block("ts", {&t, &arm, &force}, stride) + (impacts.empty() ? "" : block("imp", impacts));
    std::string plot =
        "plot $ts using 1:2 axes x1y1 with lines lw 1.5 lc rgb '#1f4e9c' title 'arm angle (left axis)', "
        "$ts using 1:3 axes x1y2 with lines lw 1.2 lc rgb '#d35400' title 'handle contact force (right axis)'";
    if (!impacts.empty()) {
      plot += fmt::format(", $imp using 1:2 axes x1y1 with points pt 9 ps 1.6 lc rgb '#c0392b' title {}",
                          gq(fmt::format("impacts: arm reaches handle ({})", impacts.size())));
    }
    j.commands = std::string(kCommon) +
                 fmt::format("set title {}\n"
                             "set xlabel 'time [s]'\nset ylabel {}\n"
                             "set y2label {}\nset ytics nomirror\nset y2tics\n"
                             "set y2range [0:*]\nset key top right\n",
                             gq(impacts.empty() ? "Support arm angle and handle contact force (no impacts)"
                                                : "Support arm angle and handle contact force, impacts marked"),
                             gq(axis_label(arm_angle)), gq(axis_label(handle_force))) +
                 plot + "\n";
    plan.jobs.push_back(std::move(j));
    plan.notes.push_back(fmt::format("{} impacts marked", impacts.size()));
  }
  return plan;
}

// ---------------------------------------------------------------------------------------------
// a sweep (ntsu doe)

const std::vector<std::string> kStudyResponses = {"seeding_intensity_mm", "vertical_force_N",
                                                  "max_amplitude_mm"};

/// Distinct values (to 1e-9 relative), ascending, each with the rows that hold it.
std::vector<std::pair<double, std::vector<std::size_t>>> level_rows(const std::vector<double>& x) {
  std::vector<std::pair<double, std::vector<std::size_t>>> acc;
  for (std::size_t i = 0; i < x.size(); ++i) {
    auto it = std::find_if(acc.begin(), acc.end(), [&](const auto& a) {
      return std::abs(a.first - x[i]) <= 1e-9 * std::max(1.0, std::abs(x[i]));
    });
    if (it == acc.end()) acc.push_back({x[i], {i}});
    else it->second.push_back(i);
  }
  std::sort(acc.begin(), acc.end());
  return acc;
}

/// Distinct values (to 1e-9 relative) with the mean of `y` at each, ascending.
std::vector<std::pair<double, double>> level_means(const std::vector<double>& x, const std::vector<double>& y) {
  std::vector<std::pair<double, double>> out;
  for (const auto& [level, rows] : level_rows(x)) {
    double sum = 0.0;
    for (std::size_t i : rows) sum += y[i];
    out.push_back({level, sum / static_cast<double>(rows.size())});
  }
  return out;
}

/// Replicated rows (ntsu doe --replicates): per level of x, the mean of the rows' means and the
/// 95% interval of that mean from the random fields alone, mean +- t * sqrt(sum s_i^2 / R_i) / m
/// over the level's m rows (t of the pooled sum (R_i - 1) degrees of freedom; one row: its own
/// interval). A level with a row of fewer than 2 replicates has no interval (left out).
std::vector<std::vector<double>> level_intervals(const std::vector<double>& x, const std::vector<double>& y,
                                                 const std::vector<double>& sd, const std::vector<double>& count) {
  std::vector<std::vector<double>> out;
  for (const auto& [level, rows] : level_rows(x)) {
    double sum = 0.0, var = 0.0, df = 0.0;
    bool known = true;
    for (std::size_t i : rows) {
      sum += y[i];
      known = known && count[i] >= 2.0 && std::isfinite(sd[i]);
      if (known) {
        var += sd[i] * sd[i] / count[i];
        df += count[i] - 1.0;
      }
    }
    if (!known) continue;
    const double m = static_cast<double>(rows.size());
    const double half = gsl_cdf_tdist_Pinv(0.975, df) * std::sqrt(var) / m;
    out.push_back({level, sum / m, sum / m - half, sum / m + half});
  }
  return out;
}

Plan plan_sweep(const fs::path& dir, const std::optional<fs::path>& reference_file) {
  Plan plan;
  const Table results = Table::read_csv(dir / "results.csv");

  // Factor and response names: rsm.json, else the '# factors:' provenance line, else the columns
  // between 'test' and the first study response.
  std::vector<std::string> factors, responses;
  const fs::path rsm_file = dir / "rsm.json";
  if (fs::exists(rsm_file)) {
    const Json r = read_json(rsm_file);
    if (r.contains("factors") && r["factors"].is_array()) {
      for (const auto& f : r["factors"]) {
        if (f.is_object() && f.contains("name") && f["name"].is_string()) factors.push_back(f["name"].get<std::string>());
      }
    }
    if (r.contains("responses") && r["responses"].is_array()) {
      for (const auto& s : r["responses"]) {
        if (s.is_string()) responses.push_back(s.get<std::string>());
      }
    }
  }
  if (factors.empty()) {
    for (const std::string& c : results.comments()) {
      if (!c.starts_with("factors: ")) continue;
      try {
        for (const auto& f : Json::parse(c.substr(9))) factors.push_back(f.at("name").get<std::string>());
      } catch (const Json::exception&) {
        factors.clear();
      }
    }
  }
  if (factors.empty()) {
    bool in = false;
    for (const std::string& c : results.columns()) {
      if (std::find(kStudyResponses.begin(), kStudyResponses.end(), c) != kStudyResponses.end()) break;
      if (in) factors.push_back(c);
      if (c == "test") in = true;
    }
  }
  if (responses.empty()) {
    for (const auto& r : kStudyResponses) {
      if (results.has_column(r)) responses.push_back(r);
    }
  }
  std::erase_if(factors, [&](const std::string& f) { return !results.has_column(f); });
  std::erase_if(responses, [&](const std::string& r) { return !results.has_column(r); });
  if (factors.empty() || responses.empty()) {
    throw InputError(results.source() + ": no factor or response columns found (columns: " + results.column_list() + ")");
  }

  // The ok runs as a table of numbers (failed runs have empty metric cells).
  std::vector<std::string> keep = {"test"};
  keep.insert(keep.end(), factors.begin(), factors.end());
  keep.insert(keep.end(), responses.begin(), responses.end());
  // Replicated rows (ntsu doe --replicates): their counts, sds and intervals come along (the
  // response surfaces use them as pure error, the plots draw the intervals).
  const bool replicated = results.has_column(kReplicatesColumn);
  if (replicated) {
    keep.push_back(kReplicatesColumn);
    for (const auto& r : responses) {
      for (const char* s : {"_sd", "_ci95_low", "_ci95_high"}) keep.push_back(r + s);
    }
  }
  for (const auto& k : keep) {
    if (!results.has_column(k)) throw InputError(results.source() + ": no column '" + k + "'");
  }
  std::vector<std::vector<std::string>> cells;
  for (const auto& k : keep) cells.push_back(results.text(k));
  const std::vector<std::string> status =
      results.has_column("status") ? results.text("status") : std::vector<std::string>(results.rows(), "ok");
  std::string ok_csv;
  for (std::size_t c = 0; c < keep.size(); ++c) ok_csv += (c ? "," : "") + keep[c];
  ok_csv += '\n';
  std::size_t ok_runs = 0;
  for (std::size_t r = 0; r < results.rows(); ++r) {
    if (status[r] != "ok" && status[r] != "partial") continue;  // partial: the ok replicates
    ++ok_runs;
    for (std::size_t c = 0; c < keep.size(); ++c) ok_csv += (c ? "," : "") + cells[c][r];
    ok_csv += '\n';
  }
  if (ok_runs == 0) throw InputError(results.source() + ": no run with status ok");
  const Table ok = Table::parse_csv(ok_csv, results.source() + " (ok runs)");
  if (ok_runs < results.rows()) plan.notes.push_back(fmt::format("{} of {} runs ok", ok_runs, results.rows()));

  // Reference values.
  std::optional<Table> ref;
  try {
    if (reference_file) {
      ref = Table::read_csv(*reference_file);
    } else {
      const auto manifest = field_data::load_reference_manifest();
      ref = field_data::read_verified_table(manifest, "doe_results_calibration.csv");
    }
  } catch (const std::exception& e) {
    if (reference_file) throw;
    plan.notes.push_back(std::string("no reference values (") + e.what() + ")");
  }

  const std::vector<double> test = ok.numeric("test");
  std::map<std::string, std::vector<double>> x, yv;
  for (const auto& f : factors) x[f] = ok.numeric(f);
  for (const auto& r : responses) yv[r] = ok.numeric(r);
  std::vector<double> counts;
  std::map<std::string, std::vector<double>> sdv, lov, hiv;
  if (replicated) {
    counts = ok.numeric(kReplicatesColumn);
    for (const auto& r : responses) {
      sdv[r] = ok.numeric_or_empty(r + "_sd");
      lov[r] = ok.numeric_or_empty(r + "_ci95_low");
      hiv[r] = ok.numeric_or_empty(r + "_ci95_high");
    }
  }

  // Main effects: one panel per factor.
  for (const auto& resp : responses) {
    const bool has_ref = ref && ref->has_column(resp);
    PlotJob j;
    j.name = "main_effects_" + resp;
    j.width = 440 * static_cast<int>(factors.size()) + 60;
    j.height = 480;
    j.commands = std::string(kCommon) +
                 fmt::format("set multiplot layout 1,{} title {} font ',13'\n", factors.size(),
                             gq("Main effects on " + quantity(resp) + ": mean response per factor level"));
    for (std::size_t fi = 0; fi < factors.size(); ++fi) {
      const std::string& f = factors[fi];
      std::vector<std::vector<double>> sim_rows;
      for (const auto& [lv, m] : level_means(x[f], yv[resp])) sim_rows.push_back({lv, m});
      const std::string sb = fmt::format("sim{}", fi), rb = fmt::format("ref{}", fi);
      j.data += block(sb, sim_rows);
      std::string plot = fmt::format("plot ${} using 1:2 with linespoints lw 2 pt 7 ps 1.2 lc rgb '#1f4e9c' title {}",
                                     sb, gq(fmt::format("simulated ({} runs)", ok_runs)));
      if (replicated) {
        const auto bars = level_intervals(x[f], yv[resp], sdv[resp], counts);
        if (!bars.empty()) {
          const std::string eb = fmt::format("ci{}", fi);
          j.data += block(eb, bars);
          plot += fmt::format(", ${} using 1:2:3:4 with yerrorbars lw 1.5 pt 7 ps 0.1 lc rgb '#1f4e9c' title "
                              "'95% interval (replicates)'",
                              eb);
        }
      }
      if (has_ref && ref->has_column(f)) {
        std::vector<std::vector<double>> ref_rows;
        for (const auto& [lv, m] : level_means(ref->numeric(f), ref->numeric(resp))) ref_rows.push_back({lv, m});
        j.data += block(rb, ref_rows);
        plot += fmt::format(", ${} using 1:2 with linespoints lw 2 dt 2 pt 5 ps 1.2 lc rgb '#c0392b' title {}", rb,
                            gq(fmt::format("reference ({} runs)", ref->rows())));
      }
      j.commands += fmt::format("set title {}\nset xlabel {}\nset ylabel {}\nset offsets graph 0.08, graph 0.08, graph 0.1, graph 0.1\n"
                                "set key bottom center\n",
                                gq(quantity(f)), gq(axis_label(f)), gq(axis_label(resp))) +
                    plot + "\n";
    }
    j.commands += "unset multiplot\n";
    plan.jobs.push_back(std::move(j));
  }

  // Response surfaces of each factor pair, the others at their centre.
  std::optional<RsmStudy> study;
  try {
    RsmSpec spec;
    spec.factors = factors;
    spec.responses = responses;
    study = fit_rsm(ok, spec);
  } catch (const RsmError& e) {
    plan.notes.push_back(std::string("no response-surface contours: ") + e.what());
  }
  if (study) {
    constexpr int kGrid = 41;
    for (const ResponseSurface& s : study->surfaces) {
      for (std::size_t a = 0; a < factors.size(); ++a) {
        for (std::size_t b = a + 1; b < factors.size(); ++b) {
          const FactorCoding& ca = study->coding[a];
          const FactorCoding& cb = study->coding[b];
          std::vector<std::vector<double>> grid;
          for (int ia = 0; ia < kGrid; ++ia) {
            const double xa = -1.0 + 2.0 * ia / (kGrid - 1);
            for (int ib = 0; ib < kGrid; ++ib) {
              const double xb = -1.0 + 2.0 * ib / (kGrid - 1);
              std::vector<double> coded(factors.size(), 0.0);
              coded[a] = xa;
              coded[b] = xb;
              grid.push_back({ca.centre + xa * ca.half_range, cb.centre + xb * cb.half_range, s.predict_coded(coded)});
            }
            grid.push_back({});
          }
          double zmin = INFINITY, zmax = -INFINITY;
          for (const auto& g : grid) {
            if (g.size() == 3) { zmin = std::min(zmin, g[2]); zmax = std::max(zmax, g[2]); }
          }
          if (!(zmax > zmin)) { zmin -= 1.0; zmax += 1.0; }
          std::vector<std::vector<double>> pts;
          for (std::size_t r = 0; r < test.size(); ++r) pts.push_back({x[factors[a]][r], x[factors[b]][r], yv[s.response][r]});
          std::string others;
          for (std::size_t c = 0; c < factors.size(); ++c) {
            if (c == a || c == b) continue;
            others += fmt::format("{}{} = {:g}", others.empty() ? "" : ", ", quantity(factors[c]), study->coding[c].centre);
          }
          PlotJob j;
          j.name = "contour_" + s.response + "_" + factors[a] + "_" + factors[b];
          j.width = 820;
          j.height = 640;
          j.data = block("grid", grid) + block("pts", pts);
          j.commands =
              std::string(kCommon) +
              fmt::format("set title {}\nset xlabel {}\nset ylabel {}\nset cblabel {}\n"
                          "set xrange [{}:{}]\nset yrange [{}:{}]\nset cbrange [{}:{}]\n"
                          // contour lines of the grid into a data block, then a 2-D map
                          "set contour base\nset cntrparam levels auto 10\nunset surface\n"
                          "undefine $cont\nset table $cont\nsplot $grid using 1:2:3 with lines notitle\nunset table\n"
                          "unset contour\nset surface\nset palette rgbformulae 33,13,10\n"
                          "set style textbox opaque noborder\nset key below\nset bmargin 6\nset size ratio 0.85\n"
                          "plot $grid using 1:2:3 with image notitle, "
                          "$cont using 1:2 with lines lw 1.2 lc rgb 'black' title 'contours of the fitted quadratic', "
                          "$cont every 80::15 using 1:2:(sprintf('%.4g', $3)) with labels boxed font ',8' notitle, "
                          "$pts using 1:2 with points pt 7 ps 1.3 lc rgb 'black' title 'runs (projected)'\n",
                          gq(fmt::format("{}: response surface over {} and {} ({})", quantity(s.response),
                                         quantity(factors[a]), quantity(factors[b]),
                                         others.empty() ? "no other factor" : others + " (centre)")),
                          gq(axis_label(factors[a])), gq(axis_label(factors[b])), gq(axis_label(s.response)),
                          num(ca.min), num(ca.max), num(cb.min), num(cb.max), num(zmin), num(zmax));
          plan.jobs.push_back(std::move(j));
        }
      }
    }
  }

  // Simulated against reference, joined by test (else the RSM fit against the simulated runs).
  for (const auto& resp : responses) {
    std::vector<std::vector<double>> pts;  // x, y, test, ok row
    std::string title, xl, yl, series;
    bool simulated_on_x = false;
    if (ref && ref->has_column(resp) && ref->has_column("test")) {
      const std::vector<double> rt = ref->numeric("test"), rv = ref->numeric(resp);
      for (std::size_t i = 0; i < rt.size(); ++i) {
        for (std::size_t k = 0; k < test.size(); ++k) {
          if (test[k] == rt[i]) pts.push_back({rv[i], yv[resp][k], rt[i], static_cast<double>(k)});
        }
      }
      title = quantity(resp) + ": simulated against reference (joined by test)";
      xl = "reference (actual) " + axis_label(resp);
      yl = "simulated (predicted) " + axis_label(resp);
      series = fmt::format("tests ({})", pts.size());
    }
    if (pts.empty() && study) {
      const auto it = std::find_if(study->surfaces.begin(), study->surfaces.end(),
                                   [&](const ResponseSurface& s) { return s.response == resp; });
      if (it != study->surfaces.end()) {
        for (std::size_t k = 0; k < test.size(); ++k) pts.push_back({yv[resp][k], it->fitted[k], test[k], static_cast<double>(k)});
        simulated_on_x = true;
        title = quantity(resp) + ": response-surface fit against simulated (no reference values)";
        xl = "simulated (actual) " + axis_label(resp);
        yl = "quadratic fit (predicted) " + axis_label(resp);
        series = fmt::format("runs ({})", pts.size());
      }
    }
    if (pts.empty()) {
      plan.notes.push_back("no predicted-vs-actual plot of " + resp);
      continue;
    }
    // The simulated value's 95% interval from its replicates (where known), on its axis.
    std::vector<std::vector<double>> bars;
    if (replicated) {
      for (const auto& p : pts) {
        const std::size_t k = static_cast<std::size_t>(p[3]);
        if (std::isfinite(lov[resp][k]) && std::isfinite(hiv[resp][k])) {
          bars.push_back({p[0], p[1], lov[resp][k], hiv[resp][k]});
        }
      }
    }
    for (auto& p : pts) p.resize(3);
    double lo = pts.front()[0], hi = lo;
    for (const auto& p : pts) {
      lo = std::min({lo, p[0], p[1]});
      hi = std::max({hi, p[0], p[1]});
    }
    for (const auto& b : bars) {
      lo = std::min(lo, b[2]);
      hi = std::max(hi, b[3]);
    }
    const double pad = 0.05 * std::max(hi - lo, 1e-9 * std::max(1.0, std::abs(hi)));
    lo -= pad;
    hi += pad;
    PlotJob j;
    j.name = "simulated_vs_reference_" + resp;
    j.width = 700;
    j.height = 640;
    j.data = block("pts", pts) + block("diag", {{lo, lo}, {hi, hi}});
    std::string interval;
    if (!bars.empty()) {
      j.data += block("ci", bars);
      interval = fmt::format("$ci using 1:2:3:4 with {} lw 1.2 pt 7 ps 0.1 lc rgb '#1f4e9c' title "
                             "'95% interval of the simulated mean (replicates)', ",
                             simulated_on_x ? "xerrorbars" : "yerrorbars");
    }
    j.commands = std::string(kCommon) +
                 fmt::format("set title {}\nset xlabel {}\nset ylabel {}\nset xrange [{}:{}]\nset yrange [{}:{}]\n"
                             "set size ratio -1\nset key top left\n"
                             "plot $diag using 1:2 with lines lw 1.5 dt 2 lc rgb '#555555' title '1:1', {}"
                             "$pts using 1:2 with points pt 7 ps 1.3 lc rgb '#1f4e9c' title {}, "
                             "$pts using 1:2:(sprintf('%d', int($3))) with labels offset 1.2, 0.6 font ',8' notitle\n",
                             gq(title), gq(xl), gq(yl), num(lo), num(hi), num(lo), num(hi), interval, gq(series));
    plan.jobs.push_back(std::move(j));
  }
  plan.notes.push_back(fmt::format("{} factors, {} responses, {} ok runs{}", factors.size(), responses.size(), ok_runs,
                                   ref ? fmt::format(", reference {}", ref->source()) : ""));
  return plan;
}

// ---------------------------------------------------------------------------------------------
// a cone test

Plan plan_cone(const fs::path& dir) {
  Plan plan;
  const Table t = Table::read_csv(dir / "cone_index.csv");
  const std::vector<double> depth = column_or_throw(t, "depth_mm");
  const std::vector<double> raw = column_or_throw(t, "ci_MPa");
  const bool smoothed = t.has_column("ci_smoothed_MPa");
  const std::vector<double> sm = smoothed ? t.numeric("ci_smoothed_MPa") : std::vector<double>{};
  std::vector<std::string> soil = t.has_column("soil") ? t.text("soil") : std::vector<std::string>(t.rows());
  std::vector<std::string> soils;
  for (const auto& s : soil) {
    if (std::find(soils.begin(), soils.end(), s) == soils.end()) soils.push_back(s);
  }

  // Summary readings ci_<d>mm_MPa.
  std::vector<std::vector<double>> readings;
  const fs::path summary_file = dir / "summary.json";
  if (fs::exists(summary_file)) {
    const Json s = read_json(summary_file);
    static const std::regex key(R"(ci_([0-9]+(\.[0-9]+)?)mm_MPa)");
    for (const auto& [k, v] : s.items()) {
      std::smatch m;
      if (std::regex_match(k, m, key) && v.is_number()) readings.push_back({std::stod(m[1].str()), v.get<double>()});
    }
    std::sort(readings.begin(), readings.end());
  }

  PlotJob j;
  j.name = "cone_index";
  j.width = 860;
  j.height = 600;
  static const char* colours[] = {"#1f4e9c", "#d35400", "#27ae60", "#8e44ad", "#7f8c8d"};
  std::string plot = "plot ";
  for (std::size_t si = 0; si < soils.size(); ++si) {
    std::vector<std::vector<double>> rows;
    for (std::size_t i = 0; i < depth.size(); ++i) {
      if (soil[i] == soils[si]) rows.push_back({depth[i], raw[i], smoothed ? sm[i] : NAN});
    }
    const std::string b = fmt::format("ci{}", si);
    const std::string label = soils[si].empty() ? "" : soils[si] + ": ";
    const char* colour = colours[si % std::size(colours)];
    j.data += block(b, rows);
    plot += fmt::format("${0} using 1:2 with points pt 7 ps 0.5 lc rgb '{1}' title {2}, ", b, colour,
                        gq(label + "cone index (raw)"));
    if (smoothed) {
      plot += fmt::format("${0} using 1:3 with lines lw 2.2 lc rgb '{1}' title {2}, ", b, colour,
                          gq(label + "cone index (smoothed)"));
    }
  }
  if (!readings.empty()) {
    j.data += block("rd", readings);
    plot += "$rd using 1:2 with points pt 5 ps 1.4 lc rgb 'black' title 'summary readings', ";
  }
  const std::vector<std::pair<double, const char*>> levels = {{0.12, "#2e86c1"}, {0.18, "#28b463"}, {0.25, "#cb4335"}};
  for (std::size_t l = 0; l < levels.size(); ++l) {
    plot += fmt::format("{} with lines dt 2 lw 1.5 lc rgb '{}' title {}{}", num(levels[l].first), levels[l].second,
                        gq(fmt::format("reference {:.2f} MPa (level {})", levels[l].first, l + 1)),
                        l + 1 < levels.size() ? ", " : "\n");
  }
  j.commands = std::string(kCommon) +
               "set title 'Cone index against depth, with the study''s reference levels'\n"
               "set xlabel 'depth [mm]'\nset ylabel 'cone index [MPa]'\nset yrange [0:*]\nset offsets 0, 0, graph 0.08, 0\n"
               "set key outside right top\nset samples 2\n" +
               plot;
  plan.jobs.push_back(std::move(j));
  plan.notes.push_back(fmt::format("{} depth samples{}", depth.size(),
                                   soils.size() > 1 ? fmt::format(", {} soils", soils.size()) : ""));
  return plan;
}

// ---------------------------------------------------------------------------------------------
// the force laws against the tool tests (ntsu calibrate --forces)

Plan plan_forces(const fs::path& dir) {
  Plan plan;
  const Table t = Table::read_csv(dir / "forces.csv");
  const std::vector<std::string> part = t.text("part");
  const std::vector<double> depth = column_or_throw(t, "depth_mm"), speed = column_or_throw(t, "speed_m_per_s");
  static const char* colours[] = {"#1f4e9c", "#d35400", "#27ae60", "#8e44ad", "#7f8c8d"};
  struct Panel {
    const char* name;
    std::vector<std::string> parts;
    const char* x_label;
    const char* measured;
    const char* law;
    const char* y_label;
  };
  const std::vector<Panel> panels = {
      {"opener_vertical", {"opener"}, "depth below the mean surface [mm]", "vertical_N", "law_vertical_N", "opener vertical force [N]"},
      {"opener_draft", {"opener"}, "depth below the mean surface [mm]", "draft_N", "law_draft_N", "opener draft [N]"},
      {"wheels_vertical", {"gauge_wheels", "press_wheel"}, "sinkage below the mean surface [mm]", "vertical_N", "law_vertical_N",
       "wheel vertical force [N]"},
      {"wheels_draft", {"gauge_wheels", "press_wheel"}, "sinkage below the mean surface [mm]", "draft_N", "law_draft_N",
       "wheel rolling resistance [N]"}};
  std::optional<Table> curves;
  if (fs::exists(dir / "law_curves.csv")) curves = Table::read_csv(dir / "law_curves.csv");
  for (const Panel& p : panels) {
    const std::vector<double> y = column_or_throw(t, p.measured), law = column_or_throw(t, p.law);
    const std::string sd_col = std::string(p.measured).replace(std::string(p.measured).find("_N"), 2, "_sd_N");
    const std::vector<double> sd = column_or_throw(t, sd_col);
    // one series per (part, speed)
    std::vector<std::pair<std::string, double>> series;
    for (std::size_t i = 0; i < t.rows(); ++i) {
      if (std::find(p.parts.begin(), p.parts.end(), part[i]) == p.parts.end()) continue;
      const std::pair<std::string, double> key{part[i], speed[i]};
      if (std::find(series.begin(), series.end(), key) == series.end()) series.push_back(key);
    }
    if (series.empty()) continue;
    PlotJob j;
    j.name = std::string("forces_") + p.name;
    std::string plot = "plot ";
    for (std::size_t s = 0; s < series.size(); ++s) {
      std::vector<std::vector<double>> rows;
      for (std::size_t i = 0; i < t.rows(); ++i)
        if (part[i] == series[s].first && speed[i] == series[s].second) rows.push_back({depth[i], y[i], sd[i], law[i]});
      std::sort(rows.begin(), rows.end());
      const std::string b = fmt::format("f{}", s);
      j.data += block(b, rows);
      std::string line = fmt::format("${} using 1:4", b);  // the law at the points, or on its 1 mm grid
      if (curves) {
        const std::vector<std::string> cp = curves->text("part");
        const std::vector<double> cv = column_or_throw(*curves, "speed_m_per_s"), cd = column_or_throw(*curves, "depth_mm"),
                                  cy = column_or_throw(*curves, p.law);
        std::vector<std::vector<double>> crow;
        for (std::size_t i = 0; i < curves->rows(); ++i)
          if (cp[i] == series[s].first && cv[i] == series[s].second) crow.push_back({cd[i], cy[i]});
        if (!crow.empty()) {
          j.data += block(b + "c", crow);
          line = fmt::format("${}c using 1:2", b);
        }
      }
      const char* colour = colours[s % std::size(colours)];
      const std::string label = fmt::format("{} {:g} m/s", series[s].first, series[s].second);
      plot += fmt::format("${0} using 1:2:3 with yerrorbars pt 7 ps 1.2 lc rgb '{1}' title {2}, "
                          "{5} with lines lw 2 lc rgb '{1}' title {3}{4}",
                          b, colour, gq(label + ": DEM tool tests (mean, sd)"), gq(label + ": fitted law"),
                          s + 1 < series.size() ? ", " : "\n", line);
    }
    j.commands = std::string(kCommon) + fmt::format("set title {}\nset xlabel {}\nset ylabel {}\nset key top left\n"
                                                    "set yrange [0:*]\nset offsets graph 0.05, graph 0.05, graph 0.05, 0\n",
                                                    gq(std::string("The surrogate's law against the DEM: ") + p.y_label),
                                                    gq(p.x_label), gq(p.y_label)) +
                 plot;
    plan.jobs.push_back(std::move(j));
  }
  if (fs::exists(dir / "loading_pass.csv")) {
    const Table lp = Table::read_csv(dir / "loading_pass.csv");
    const std::vector<std::string> phase = lp.text("phase");
    const std::vector<double> d = column_or_throw(lp, "depth_mm"), v = column_or_throw(lp, "vertical_N"),
                              law = column_or_throw(lp, "law_vertical_N");
    std::vector<std::vector<double>> down, up;
    for (std::size_t i = 0; i < lp.rows(); ++i) (phase[i] == "loading" ? down : up).push_back({d[i], v[i], law[i]});
    PlotJob j;
    j.name = "forces_loading_pass";
    j.data = block("dn", down) + block("up", up);
    j.commands = std::string(kCommon) +
                 "set title 'The opener taken down and back up: the loading and unloading branches'\n"
                 "set xlabel 'depth below the mean surface [mm]'\nset ylabel 'opener vertical force [N]'\nset key top left\n"
                 "plot $dn using 1:2 with lines lw 1.5 lc rgb '#1f4e9c' title 'DEM, going down', "
                 "$up using 1:2 with lines lw 1.5 lc rgb '#d35400' title 'DEM, coming up', "
                 "$dn using 1:3 with lines lw 2 dt 2 lc rgb 'black' title 'fitted steady law'\n";
    plan.jobs.push_back(std::move(j));
  }
  plan.notes.push_back(fmt::format("{} tool tests", t.rows()));
  return plan;
}

// ---------------------------------------------------------------------------------------------
// a field record (ntsu field)

struct Peak {
  std::string channel;
  double amplitude = 0.0, frequency_Hz = 0.0;
};

Plan plan_field(const fs::path& dir) {
  Plan plan;
  std::optional<Json> field;
  if (fs::exists(dir / "field.json")) field = read_json(dir / "field.json");
  static const char* colours[] = {"#1f4e9c", "#d35400", "#27ae60", "#8e44ad", "#16a085", "#7f8c8d", "black"};

  /// Every column but `x` (and the in_window flag) as curves.
  auto curves = [](const Table& t, const std::string& xcol) {
    std::vector<std::string> out;
    for (const auto& c : t.columns()) {
      if (c != xcol && c != "in_window") out.push_back(c);
    }
    return out;
  };
  auto label_of = [](const std::string& c) {
    std::string s = c.ends_with("_mm") ? c.substr(0, c.size() - 3) : c;
    return s == "mean" ? std::string("mean of channels") : "channel " + s;
  };

  if (fs::exists(dir / "displacement.csv")) {
    const Table t = Table::read_csv(dir / "displacement.csv");
    const std::vector<double> time = column_or_throw(t, "time_s");
    const std::vector<std::string> cs = curves(t, "time_s");
    if (cs.empty()) throw InputError(t.source() + ": no channel column beside time_s");
    std::vector<std::vector<double>> cols;
    for (const auto& c : cs) cols.push_back(t.numeric(c));
    std::vector<const std::vector<double>*> ptrs = {&time};
    for (const auto& c : cols) ptrs.push_back(&c);
    PlotJob j;
    j.name = "field_displacement";
    j.data = columns_block("d", ptrs, stride_for(time.size()));
    std::string win;
    if (field && field->contains("window") && (*field)["window"].is_object() &&
        (*field)["window"].value("start_s", Json()).is_number() && (*field)["window"].value("end_s", Json()).is_number()) {
      const double a = (*field)["window"]["start_s"].get<double>(), b = (*field)["window"]["end_s"].get<double>();
      win = fmt::format("set object 1 rect from {}, graph 0 to {}, graph 1 behind fc rgb '#cfe0f3' fs solid 0.6 noborder\n",
                        num(a), num(b));
      win += fmt::format("plot NaN with boxes fs solid 0.6 fc rgb '#cfe0f3' title {}, ",
                         gq(fmt::format("stable window [{:g}, {:g}) s", a, b)));
    } else {
      win = "plot ";
    }
    std::string plot;
    for (std::size_t c = 0; c < cs.size(); ++c) {
      plot += fmt::format("$d using 1:{} with lines lw {} lc rgb '{}' title {}{}", c + 2, cs[c] == "mean_mm" ? 2.2 : 1.2,
                          cs[c] == "mean_mm" ? "black" : colours[c % 6], gq(label_of(cs[c])),
                          c + 1 < cs.size() ? ", " : "\n");
    }
    j.commands = std::string(kCommon) +
                 "set title 'Field record: vertical displacement from the accelerometers'\n"
                 "set xlabel 'time [s]'\nset ylabel 'vertical displacement [mm]'\nset key top right\n" +
                 win + plot;
    plan.jobs.push_back(std::move(j));
  }

  if (fs::exists(dir / "spectrum.csv")) {
    const Table t = Table::read_csv(dir / "spectrum.csv");
    const std::vector<double> f = column_or_throw(t, "frequency_Hz");
    const std::vector<std::string> cs = curves(t, "frequency_Hz");
    if (cs.empty()) throw InputError(t.source() + ": no amplitude column beside frequency_Hz");
    std::vector<std::vector<double>> cols;
    for (const auto& c : cs) cols.push_back(t.numeric(c));
    std::vector<const std::vector<double>*> ptrs = {&f};
    for (const auto& c : cols) ptrs.push_back(&c);

    // Main peaks: field.json's per channel, else the largest bin of each curve.
    std::vector<Peak> peaks;
    if (field && field->contains("channels") && (*field)["channels"].is_array()) {
      for (const auto& ch : (*field)["channels"]) {
        if (ch.is_object() && ch.value("max_amplitude_mm", Json()).is_number() &&
            ch.value("main_frequency_Hz", Json()).is_number()) {
          peaks.push_back({ch.value("channel", std::string("?")), ch["max_amplitude_mm"].get<double>(),
                           ch["main_frequency_Hz"].get<double>()});
        }
      }
    }
    if (peaks.empty()) {
      for (std::size_t c = 0; c < cs.size(); ++c) {
        if (cols[c].empty()) continue;
        const auto it = std::max_element(cols[c].begin(), cols[c].end());
        const auto k = static_cast<std::size_t>(it - cols[c].begin());
        peaks.push_back({cs[c], *it, f[k]});
      }
    }
    PlotJob j;
    j.name = "field_spectrum";
    std::vector<std::vector<double>> pk;
    std::string labels;
    for (std::size_t p = 0; p < peaks.size(); ++p) {
      pk.push_back({peaks[p].frequency_Hz, peaks[p].amplitude});
      labels += fmt::format("set label {} {} at {}, {} offset 1, {} font ',9'\n", p + 1,
                            gq(fmt::format("{}: {:.2f} mm at {:.2f} Hz", peaks[p].channel, peaks[p].amplitude,
                                           peaks[p].frequency_Hz)),
                            num(peaks[p].frequency_Hz), num(peaks[p].amplitude), 0.4 + 0.9 * static_cast<double>(p));
    }
    j.data = columns_block("s", ptrs) + block("pk", pk);
    std::string plot = "plot ";
    for (std::size_t c = 0; c < cs.size(); ++c) {
      plot += fmt::format("$s using 1:{} with linespoints pt 7 ps 0.4 lw {} lc rgb '{}' title {}, ", c + 2,
                          cs[c] == "mean_mm" ? 2.2 : 1.2, cs[c] == "mean_mm" ? "black" : colours[c % 6],
                          gq(label_of(cs[c])));
    }
    plot += "$pk using 1:2 with points pt 6 ps 2 lw 2 lc rgb '#c0392b' title 'main peaks'\n";
    const double fmax = f.empty() ? 50.0 : std::min(50.0, f.back());
    j.commands = std::string(kCommon) +
                 fmt::format("set title 'Field record: amplitude spectrum of the displacement'\n"
                             "set xlabel 'frequency [Hz]'\nset ylabel 'amplitude [mm]'\nset xrange [0:{}]\n"
                             "set yrange [0:*]\nset offsets 0, 0, graph 0.15, 0\nset key top right\n",
                             num(fmax)) +
                 labels + plot;
    plan.jobs.push_back(std::move(j));
  }
  return plan;
}

// ---------------------------------------------------------------------------------------------
// running gnuplot

/// Removes the listed files when it goes out of scope.
struct TempFiles {
  std::vector<fs::path> files;
  TempFiles() = default;
  TempFiles(const TempFiles&) = delete;
  TempFiles& operator=(const TempFiles&) = delete;
  ~TempFiles() {
    std::error_code ec;
    for (const auto& f : files) fs::remove(f, ec);
  }
};

void write_text(const fs::path& file, const std::string& text) {
  try {
    field_data::write_file_atomically(file, text);
  } catch (const OutputError& e) {
    throw PlotOutputError(e.what());
  }
}

/// gnuplot's captured stderr (for the message of a failure).
std::string read_capture(const fs::path& file) {
  try {
    return field_data::read_text_file(file, "gnuplot error capture");
  } catch (const InputError& e) {
    return std::string("(no message: ") + e.what() + ")";
  }
}

struct Running {
  pid_t pid = 0;
  std::size_t job = 0;
};

pid_t spawn_gnuplot(const fs::path& gnuplot, const fs::path& script, const fs::path& err) {
  try {
    return spawn_process({gnuplot.string(), script.string()}, {}, err);
  } catch (const std::system_error& e) {
    throw PlotError(fmt::format("cannot start gnuplot ({}): {}", gnuplot.string(), e.code().message()));
  }
}

bool is_executable(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
}

/// The study's Fig. 8: measured and simulated maximum amplitude and main frequency per speed, with
/// the study's frequency band shaded (validation.json of ntsu validate). Without a field record the
/// measured side is absent and the study's stated amplitude errors are drawn instead.
Plan plan_validation(const fs::path& dir) {
  Plan plan;
  const fs::path file = dir / "validation.json";
  const Json v = read_json(file);
  if (!v.contains("rows") || !v["rows"].is_array() || v["rows"].empty()) {
    throw InputError(file.string() + ": no rows to plot");
  }
  double band_lo = 4.0, band_hi = 10.0;
  if (v.contains("frequency_band_Hz") && v["frequency_band_Hz"].is_array() && v["frequency_band_Hz"].size() == 2 &&
      v["frequency_band_Hz"][0].is_number() && v["frequency_band_Hz"][1].is_number()) {
    band_lo = v["frequency_band_Hz"][0].get<double>();
    band_hi = v["frequency_band_Hz"][1].get<double>();
  }
  auto value = [](const Json& row, const char* key) {
    return row.contains(key) && row[key].is_number() ? row[key].get<double>() : NAN;
  };
  std::vector<std::vector<double>> rows;
  for (const Json& r : v["rows"]) {
    rows.push_back({value(r, "velocity_m_per_s"), value(r, "measured_max_amplitude_mm"),
                    value(r, "simulated_max_amplitude_mm"), value(r, "study_amplitude_error_mm"),
                    value(r, "measured_main_frequency_Hz"), value(r, "simulated_main_frequency_Hz")});
  }
  const bool measured = std::any_of(rows.begin(), rows.end(), [](const auto& r) { return std::isfinite(r[1]); });
  {
    PlotJob j;
    j.name = "validation_amplitude";
    j.data = block("v", rows);
    j.commands = std::string(kCommon) +
                 "set title 'Maximum amplitude, field against simulation (cf. the study''s Fig. 8)'\n"
                 "set xlabel 'working velocity [m/s]'\nset ylabel 'maximum amplitude [mm]'\n"
                 "set key top left\nset offsets 0.15, 0.15, 0, 0\nset yrange [0:*]\n" +
                 std::string(measured ? "plot $v using 1:2 with linespoints pt 7 ps 1.5 lc rgb '#b22222' title 'measured', "
                                        "$v using 1:3 with linespoints pt 5 ps 1.5 lc rgb '#1f4e9c' title 'simulated'\n"
                                      : "plot $v using 1:3 with linespoints pt 5 ps 1.5 lc rgb '#1f4e9c' title 'simulated', "
                                        "$v using 1:4 with linespoints pt 9 ps 1.5 lc rgb '#777777' title 'study''s stated error |sim - meas|'\n");
    plan.jobs.push_back(std::move(j));
  }
  {
    PlotJob j;
    j.name = "validation_frequency";
    j.data = block("v", rows);
    j.commands = std::string(kCommon) +
                 fmt::format("set title 'Main frequency, field against simulation'\n"
                             "set xlabel 'working velocity [m/s]'\nset ylabel 'main frequency [Hz]'\n"
                             "set object 1 rect from graph 0, first {0} to graph 1, first {1} behind "
                             "fc rgb '#e3f0d8' fs solid 0.7 noborder\n"
                             "set key top left\nset offsets 0.15, 0.15, 0, 0\nset yrange [0:{2}]\n",
                             num(band_lo), num(band_hi), num(1.4 * band_hi)) +
                 fmt::format("plot NaN with boxes fs solid 0.7 fc rgb '#e3f0d8' title {}, ",
                             gq(fmt::format("study's band {:g}-{:g} Hz", band_lo, band_hi))) +
                 std::string(measured ? "$v using 1:5 with linespoints pt 7 ps 1.5 lc rgb '#b22222' title 'measured', " : "") +
                 "$v using 1:6 with linespoints pt 5 ps 1.5 lc rgb '#1f4e9c' title 'simulated'\n";
    plan.jobs.push_back(std::move(j));
  }
  if (!measured) plan.notes.push_back("no field record: the study's stated amplitude errors are drawn instead");
  return plan;
}

// ---------------------------------------------------------------------------------------------
// a sensitivity study (ntsu sensitivity)

/// Morris screening: per response, mu* bars (ranked, with their intervals) beside sigma, and the
/// mu*-sigma plane with the lines sigma/mu* = 0.1, 0.5 and 1 (Garcia Sanchez et al. 2014: below 0.1
/// nearly linear, above 1 strongly nonlinear or interacting).
Plan plan_morris(const fs::path& file, const Json& v, const std::vector<std::string>& factors) {
  Plan plan;
  auto value = [](const Json& x) { return x.is_number() ? x.get<double>() : NAN; };
  std::size_t drawn = 0;
  for (const Json& r : v["responses"]) {
    if (!r.contains("effects")) continue;
    const std::string resp = r.at("response").get<std::string>();
    struct Row {
      std::string name;
      double mu_star, lo, hi, sigma;
    };
    std::vector<Row> rows;
    for (const std::string& f : factors) {
      const Json& e = r["effects"].at(f);
      rows.push_back({f, value(e.at("mu_star")), value(e.at("mu_star_ci95")[0]), value(e.at("mu_star_ci95")[1]),
                      value(e.at("sigma"))});
    }
    if (std::none_of(rows.begin(), rows.end(), [](const Row& x) { return x.mu_star > 0.0; })) {
      plan.notes.push_back(resp + ": no elementary effect away from 0, nothing to draw");
      continue;
    }
    std::stable_sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) {
      return (std::isfinite(a.mu_star) ? a.mu_star : -1.0) > (std::isfinite(b.mu_star) ? b.mu_star : -1.0);
    });
    std::vector<std::vector<double>> bars;
    std::string xtics, labels = "$l << EOD\n";
    double top = 0.0;
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const Row& x = rows[i];
      bars.push_back({static_cast<double>(i), x.mu_star, x.lo, x.hi, x.sigma});
      xtics += fmt::format("{}{} {}", i ? ", " : "", gq(x.name), i);
      labels += fmt::format("{} {} {}\n", num(x.mu_star), num(x.sigma), x.name);  // names are [A-Za-z0-9_.-]
      for (double y : {x.mu_star, x.hi, x.sigma})
        if (std::isfinite(y)) top = std::max(top, y);
    }
    labels += "EOD\n";
    const std::string ylabel = gq("elementary effect across the range, " + axis_label(resp));
    PlotJob j;
    j.name = "sensitivity_" + resp;
    j.width = std::min(4000, std::max(900, 70 * static_cast<int>(rows.size()) + 300));
    j.data = block("s", bars);
    j.commands = std::string(kCommon) +
                 fmt::format("set title {}\nset ylabel {}\nset xtics ({}) rotate by -35\n"
                             "set xrange [-0.6:{}]\nset yrange [0:*]\nset key top right\nset boxwidth 0.35\n"
                             "set style fill solid 0.8\nset grid ytics\n"
                             "plot $s using ($1-0.18):2 with boxes lc rgb '#1f4e9c' title 'mu* (mean |EE|)', "
                             "$s using ($1-0.18):2:3:4 with yerrorbars lc rgb 'black' pt 0 title '95% bootstrap interval', "
                             "$s using ($1+0.18):5 with boxes lc rgb '#e08a1e' title 'sigma (std of EE)'\n",
                             gq(fmt::format("Morris screening of {} (r = {}, p = {}), ranked by mu*", quantity(resp),
                                            v.value("trajectories", 0), v.value("levels", 0))),
                             ylabel, xtics, num(static_cast<double>(rows.size()) - 0.4));
    plan.jobs.push_back(std::move(j));
    PlotJob m;
    m.name = "morris_" + resp;
    m.width = 900;
    m.height = 700;
    m.data = labels;
    const double t = top > 0.0 ? 1.08 * top : 1.0;
    m.commands = std::string(kCommon) +
                 fmt::format("set title {}\nset xlabel {}\nset ylabel {}\nset xrange [0:{}]\nset yrange [0:{}]\n"
                             "set key top left\n"
                             "plot x with lines dt 2 lc rgb '#c0392b' title 'sigma/mu* = 1', "
                             "0.5*x with lines dt 3 lc rgb '#777777' title 'sigma/mu* = 0.5', "
                             "0.1*x with lines dt 4 lc rgb '#aaaaaa' title 'sigma/mu* = 0.1', "
                             "$l using 1:2 with points pt 7 ps 1.3 lc rgb '#1f4e9c' notitle, "
                             "$l using 1:2:3 with labels offset char 0.8,0.6 left font ',9' notitle\n",
                             gq("Morris mu*-sigma plane of " + quantity(resp)), gq("mu* " + axis_label(resp)),
                             gq("sigma " + axis_label(resp)), num(t), num(t));
    plan.jobs.push_back(std::move(m));
    ++drawn;
  }
  if (drawn == 0) throw InputError(file.string() + ": no response with elementary effects");
  plan.notes.push_back(fmt::format("Morris screening: {} responses, {} factors", drawn, factors.size()));
  return plan;
}

Plan plan_sensitivity(const fs::path& dir) {
  Plan plan;
  const fs::path file = dir / "sensitivity.json";
  const Json v = read_json(file);
  if (!v.contains("factors") || !v["factors"].is_array() || !v.contains("responses") || !v["responses"].is_array())
    throw InputError(file.string() + ": no factors or responses");
  std::vector<std::string> factors;
  for (const Json& f : v["factors"]) factors.push_back(f.at("name").get<std::string>());
  if (v.contains("method") && v["method"].is_string() && v["method"].get<std::string>().rfind("morris", 0) == 0)
    return plan_morris(file, v, factors);
  auto value = [](const Json& x) { return x.is_number() ? x.get<double>() : NAN; };
  std::size_t drawn = 0;
  for (const Json& r : v["responses"]) {
    if (!r.contains("first") || !r.contains("total")) continue;  // too few usable runs
    const std::string resp = r.at("response").get<std::string>();
    if (!(r.contains("variance") && r["variance"].is_number() && r["variance"].get<double>() > 0.0)) {
      plan.notes.push_back(resp + ": constant over the sample, no indices to draw");
      continue;
    }
    // one row per factor: position, S1, its interval, ST, its interval
    std::vector<std::vector<double>> rows;
    for (std::size_t i = 0; i < factors.size(); ++i) {
      const Json& a = r["first"].at(factors[i]);
      const Json& b = r["total"].at(factors[i]);
      rows.push_back({static_cast<double>(i), value(a.at("value")), value(a.at("ci95")[0]), value(a.at("ci95")[1]),
                      value(b.at("value")), value(b.at("ci95")[0]), value(b.at("ci95")[1])});
    }
    std::string xtics;
    for (std::size_t i = 0; i < factors.size(); ++i)
      xtics += fmt::format("{}{} {}", i ? ", " : "", gq(factors[i]), i);
    PlotJob j;
    j.name = "sensitivity_" + resp;
    j.width = 200 * static_cast<int>(factors.size()) + 300;
    j.data = block("s", rows);
    j.commands = std::string(kCommon) +
                 fmt::format("set title {}\nset ylabel 'Sobol index'\nset xtics ({}) rotate by -20\n"
                             "set xrange [-0.6:{}]\nset yrange [*:*]\nset key top right\nset boxwidth 0.35\n"
                             "set style fill solid 0.8\nset grid ytics\n"
                             "plot $s using ($1-0.18):2 with boxes lc rgb '#1f4e9c' title 'first order S1', "
                             "$s using ($1-0.18):2:3:4 with yerrorbars lc rgb 'black' pt 0 notitle, "
                             "$s using ($1+0.18):5 with boxes lc rgb '#c0392b' title 'total ST', "
                             "$s using ($1+0.18):5:6:7 with yerrorbars lc rgb 'black' pt 0 title '95% bootstrap interval'\n",
                             gq(fmt::format("Sobol indices of {} (N = {})", quantity(resp), v.value("samples", 0))),
                             xtics, num(static_cast<double>(factors.size()) - 0.4));
    plan.jobs.push_back(std::move(j));
    ++drawn;
  }
  if (drawn == 0) throw InputError(file.string() + ": no response with indices");
  plan.notes.push_back(fmt::format("{} responses, {} factors", drawn, factors.size()));
  return plan;
}

}  // namespace

// -----------------------------------------------------------------------------------------------

std::string detect_plot_kind(const fs::path& dir) {
  if (fs::exists(dir / "results.csv")) return "sweep";
  if (fs::exists(dir / "timeseries.csv") && fs::exists(dir / "summary.json")) return "run";
  if (fs::exists(dir / "cone_index.csv")) return "cone";
  if (fs::exists(dir / "displacement.csv") || fs::exists(dir / "spectrum.csv")) return "field";
  if (fs::exists(dir / "validation.json")) return "validation";
  if (fs::exists(dir / "sensitivity.json")) return "sensitivity";
  if (fs::exists(dir / "forces.csv") && fs::exists(dir / "force_fit.json")) return "forces";
  return {};
}

fs::path find_gnuplot(const std::string& program) {
  std::string prog = program;
  std::string origin = "'" + program + "'";
  if (prog.empty()) {
    const char* env = std::getenv("NTSU_GNUPLOT");
    if (env && *env) {
      prog = env;
      origin = "NTSU_GNUPLOT='" + prog + "'";
    } else {
      prog = "gnuplot";
      origin = "'gnuplot'";
    }
  }
  const std::string install =
      "; ntsu plot needs gnuplot (with the pngcairo and svg terminals): install it with "
      "`apt-get install gnuplot-nox` (Debian/Ubuntu), or set NTSU_GNUPLOT to the gnuplot program";
  if (prog.find('/') != std::string::npos) {
    if (is_executable(prog)) return prog;
    throw GnuplotNotFound("gnuplot not found: " + origin + " is not an executable program" + install);
  }
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  std::string d;
  while (std::getline(dirs, d, ':')) {
    const fs::path candidate = fs::path(d.empty() ? "." : d) / prog;
    if (is_executable(candidate)) return candidate;
  }
  throw GnuplotNotFound("gnuplot not found: " + origin + " is not on PATH" + install);
}

PlotReport run_plot(const PlotOptions& options) {
  const fs::path& dir = options.dir;
  if (!fs::is_directory(dir)) throw InputError("ntsu plot: " + dir.string() + " is not a directory");
  PlotReport report;
  report.kind = detect_plot_kind(dir);
  if (report.kind.empty()) {
    throw InputError(
        "ntsu plot: nothing to plot in " + dir.string() +
        " (expected results.csv of ntsu doe, timeseries.csv + summary.json of ntsu simulate, cone_index.csv of a "
        "cone test, displacement.csv / spectrum.csv of ntsu field, validation.json of ntsu validate, "
        "sensitivity.json of ntsu sensitivity, or forces.csv + force_fit.json of ntsu calibrate --forces)");
  }

  // Read everything before anything is written; what DIR holds is input (InputError).
  Plan plan;
  try {
    if (report.kind == "run") plan = plan_run(dir);
    else if (report.kind == "sweep") plan = plan_sweep(dir, options.reference);
    else if (report.kind == "cone") plan = plan_cone(dir);
    else if (report.kind == "validation") plan = plan_validation(dir);
    else if (report.kind == "sensitivity") plan = plan_sensitivity(dir);
    else if (report.kind == "forces") plan = plan_forces(dir);
    else plan = plan_field(dir);
  } catch (const Json::exception& e) {
    throw InputError("ntsu plot: " + dir.string() + ": a JSON file holds an unexpected value (" + e.what() + ")");
  }
  if (options.reference && report.kind != "sweep") {
    // Read all the same: a wrong path is refused, never silently ignored.
    (void)Table::read_csv(*options.reference);
    plan.notes.push_back("the reference table " + options.reference->string() + " is for sweeps; a " + report.kind +
                         " has no reference values to draw");
  }
  const fs::path gnuplot = find_gnuplot(options.gnuplot);

  const fs::path out = options.out_dir.empty() ? dir / "plots" : options.out_dir;
  std::error_code ec;
  const bool existed = fs::exists(out, ec);
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out)) {
    throw PlotOutputError("ntsu plot: cannot create the output directory " + out.string() +
                          (ec ? " (" + ec.message() + ")" : ""));
  }

  TempFiles temps;
  std::vector<std::pair<fs::path, fs::path>> renames;  // part -> final
  try {
    // One script per plot: the data blocks, then the commands once per terminal.
    std::vector<fs::path> scripts, errs;
    for (const PlotJob& j : plan.jobs) {
      const fs::path script = out / (".ntsu-plot-" + j.name + ".gp");
      const fs::path err = out / (".ntsu-plot-" + j.name + ".err");
      std::string text = "set encoding utf8\n" + j.data;
      for (const char* ext : {"png", "svg"}) {
        const fs::path part = out / (".ntsu-plot-" + j.name + "." + ext + ".part");
        temps.files.push_back(part);
        renames.push_back({part, out / (j.name + "." + ext)});
        text += std::string(ext) == "png"
                    ? fmt::format("set terminal pngcairo noenhanced size {},{} font 'Sans,10'\n", j.width, j.height)
                    : fmt::format("reset\nset terminal svg noenhanced size {},{} font 'Sans,10' background '#ffffff'\n",
                                  j.width, j.height);
        text += "set output " + gq(part.string()) + "\n" + j.commands + "unset output\n";
      }
      temps.files.push_back(script);
      temps.files.push_back(err);
      write_text(script, text);
      scripts.push_back(script);
      errs.push_back(err);
    }

    // Run them, a few at a time; any failure stops with gnuplot's message.
    const std::size_t parallel = 4;
    std::vector<Running> running;
    std::string failure;
    auto reap = [&](const Running& r) {
      const int code = wait_process(r.pid);
      if (code != 0 && failure.empty()) {
        std::string msg = read_capture(errs[r.job]);
        if (msg.size() > 2000) msg = "..." + msg.substr(msg.size() - 2000);
        failure = fmt::format("gnuplot ({}) failed with exit status {} on plot '{}': {}", gnuplot.string(), code,
                              plan.jobs[r.job].name, msg);
      }
    };
    for (std::size_t i = 0; i < scripts.size() && failure.empty(); ++i) {
      if (running.size() >= parallel) {
        reap(running.front());
        running.erase(running.begin());
      }
      running.push_back({spawn_gnuplot(gnuplot, scripts[i], errs[i]), i});
    }
    for (const Running& r : running) reap(r);
    if (!failure.empty()) throw PlotError(failure);
    for (const auto& [part, final_name] : renames) {
      if (!fs::is_regular_file(part) || fs::file_size(part) == 0) {
        throw PlotError("gnuplot (" + gnuplot.string() + ") wrote no image " + final_name.filename().string());
      }
    }
    for (const auto& [part, final_name] : renames) {
      fs::rename(part, final_name, ec);
      if (ec) throw PlotOutputError("ntsu plot: cannot write " + final_name.string() + ": " + ec.message());
      report.files.push_back(final_name);
    }
  } catch (...) {
    for (const auto& f : temps.files) fs::remove(f, ec);
    if (!existed) fs::remove(out, ec);  // only when empty
    throw;
  }

  report.summary_text = fmt::format("ntsu plot: {} in {}: {} plots ({} files) in {}\n", report.kind, dir.string(),
                                    plan.jobs.size(), report.files.size(), out.string());
  for (const PlotJob& j : plan.jobs) report.summary_text += "  " + j.name + ".png, .svg\n";
  for (const auto& n : plan.notes) report.summary_text += "  note: " + n + "\n";
  return report;
}

}  // namespace ntsu::studies
