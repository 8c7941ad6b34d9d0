// ntsu._core: the C++ side of the Python module `ntsu` (studies/python/ntsu/__init__.py holds the
// Pythonic API and its docstrings). Every call goes through the same library entry points as the
// CLI: the one input resolver, run_simulate, run_doe, fit_rsm. Errors become Python exceptions:
// bad input ValueError, a failed computation RuntimeError, an unwritable output OSError.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <chrono>
#include <stdexcept>
#include <string>
#include <vector>

#include "ntsu/dem_studies/cone.hpp"
#include "ntsu/doe/sweep.hpp"
#include "ntsu/field/field.hpp"
#include "ntsu/fit/fit.hpp"
#include "ntsu/sensitivity/study.hpp"
#include "ntsu/errors.hpp"
#include "ntsu/field_data/cards.hpp"
#include "ntsu/field_data/table.hpp"
#include "ntsu/rsm/rsm.hpp"
#include "ntsu/run/channels.hpp"
#include "ntsu/run/commands.hpp"
#include "ntsu/run/outputs.hpp"

namespace py = pybind11;
using namespace ntsu;
using studies::Json;

namespace {

py::object to_python(const Json& j) { return py::module_::import("json").attr("loads")(j.dump()); }

/// The run options of simulate and doe, from the keyword arguments of the Python wrappers (None:
/// the CLI's default).
struct RunArgs {
  std::optional<double> velocity, ssc, cone_index, duration, settle, sample_rate, rtol, max_step;
  std::optional<std::uint64_t> seed;
  std::optional<std::string> unit_path, unit_toml, soil_path, soil_toml, soil_model, roughness, integrator,
      contact_law;
  std::optional<bool> heterogeneity;

  [[nodiscard]] studies::SimulateOptions options() const {
    studies::SimulateOptions o;
    auto& s = o.settings;
    if (velocity) s.velocity_m_per_s = *velocity;
    if (ssc) s.ssc_N_per_mm = *ssc;
    if (duration) s.duration_s = *duration;
    if (settle) s.settle_s = *settle;
    if (seed) s.seed = *seed;
    if (sample_rate) s.sample_rate_Hz = *sample_rate;
    if (rtol) s.relative_tolerance = *rtol;
    if (max_step) s.max_step_s = *max_step;
    if (soil_model) s.soil_model = *soil_model;
    if (roughness) s.roughness = *roughness;
    if (integrator) s.integrator = *integrator;
    if (contact_law) s.contact_law = *contact_law;
    if (heterogeneity) s.heterogeneity = *heterogeneity;
    o.cone_index_MPa = cone_index;
    if (unit_path) o.unit_card = *unit_path;
    if (unit_toml) o.unit_card_text = studies::SimulateOptions::CardText{"unit (dict)", *unit_toml};
    if (soil_path) o.soil_card = *soil_path;
    if (soil_toml) o.soil_card_text = studies::SimulateOptions::CardText{"soil (dict)", *soil_toml};
    if (s.soil_model == "dem")
      throw InputError("soil_model: 'dem' (the full DEM mode, minutes to hours a run, with checkpoints) runs from "
                       "the command line: ntsu simulate --soil-model dem --bed FILE; allowed here: surrogate");
    o.write_files = false;
    return o;
  }
};

RunArgs run_args(const py::kwargs& kw) {
  RunArgs a;
  const auto get = [&](const char* k, auto& field) {
    if (kw.contains(k) && !kw[k].is_none()) field = kw[k].cast<std::remove_reference_t<decltype(*field)>>();
  };
  get("velocity", a.velocity);
  get("ssc", a.ssc);
  get("cone_index", a.cone_index);
  get("duration", a.duration);
  get("settle", a.settle);
  get("sample_rate", a.sample_rate);
  get("rtol", a.rtol);
  get("max_step", a.max_step);
  get("seed", a.seed);
  get("unit_path", a.unit_path);
  get("unit_toml", a.unit_toml);
  get("soil_path", a.soil_path);
  get("soil_toml", a.soil_toml);
  get("soil_model", a.soil_model);
  get("roughness", a.roughness);
  get("integrator", a.integrator);
  get("contact_law", a.contact_law);
  get("heterogeneity", a.heterogeneity);
  return a;
}

/// One run: metrics, inputs, events and (optionally) the time series as numpy arrays.
py::dict simulate(const py::kwargs& kw) {
  const bool want_series = kw.contains("timeseries") ? kw["timeseries"].cast<bool>() : true;
  const studies::SimulateOptions o = run_args(kw).options();
  studies::RunBase base;
  studies::RunResult r;
  double wall_s = 0.0;
  {
    py::gil_scoped_release free;  // other Python threads run while this one computes
    // run_simulate's surrogate path without its files: the one resolver, then the one pipeline
    base = studies::resolve_run_base(o);
    const auto t0 = std::chrono::steady_clock::now();
    r = studies::simulate(base.unit, base.soil, base.settings);
    wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  py::dict out;
  out["metrics"] = to_python(studies::metrics_json(r.metrics));
  out["inputs"] = to_python(base.json);
  out["seed"] = base.settings.seed;
  out["ntsu_version"] = studies::ntsu_version();
  out["wall_time_s"] = wall_s;
  py::list events;
  for (const studies::EventRecord& e : r.events) {
    py::dict d;
    d["time_s"] = e.time_s;
    d["event"] = std::string(e.name());
    d["approach_velocity_m_per_s"] = e.approach_velocity_m_per_s;
    d["peak_force_N"] = e.peak_force_N;
    d["link_angle_deg"] = e.link_angle_rad * 180.0 / 3.14159265358979323846;
    d["arm_angle_deg"] = e.arm_angle_rad * 180.0 / 3.14159265358979323846;
    events.append(d);
  }
  out["events"] = events;
  if (want_series) {
    // one numpy array per channel, in the units of timeseries.csv's column names
    py::dict series;
    py::list columns;
    const std::size_t n = r.series.size();
    const auto column = [&](const std::vector<double>& si, double scale) {
      py::array_t<double> a(static_cast<py::ssize_t>(n));
      double* p = a.mutable_data();
      for (std::size_t i = 0; i < n; ++i) p[i] = scale * si[i];
      return a;
    };
    series["time_s"] = column(r.series.time_s, 1.0);
    columns.append("time_s");
    for (const studies::Channel& c : studies::channels()) {
      const std::string name(c.column);
      series[name.c_str()] = column(r.series.*c.series, c.scale);
      columns.append(name);
    }
    out["timeseries"] = series;
    out["columns"] = columns;
  }
  return out;
}

/// A table read with the one CSV reader: numeric columns as float arrays (NaN for empty cells), the
/// others as lists of str.
py::dict table_columns(const field_data::Table& t) {
  py::dict cols;
  for (const std::string& c : t.columns()) {
    try {
      const std::vector<double> v = t.numeric_or_empty(c);
      cols[c.c_str()] = py::array_t<double>(static_cast<py::ssize_t>(v.size()), v.data());
    } catch (const field_data::TableError&) {
      cols[c.c_str()] = t.text(c);
    }
  }
  return cols;
}

py::dict doe(const std::string& design, const std::optional<std::string>& factors_file, int samples,
             int centre_points, std::optional<std::uint64_t> design_seed, int jobs, bool seed_per_run,
             const std::string& out_dir, const py::kwargs& kw) {
  studies::DoeOptions d;
  d.design = design;
  if (factors_file) d.factors_file = *factors_file;
  d.samples = samples;
  d.centre_points = centre_points;
  d.design_seed = design_seed;
  d.jobs = jobs;
  d.seed_per_run = seed_per_run;
  d.base = run_args(kw).options();
  d.out_dir = out_dir;
  d.progress = false;
  d.handle_signals = false;  // Python keeps its own SIGINT handling
  studies::DoeReport rep;
  {
    py::gil_scoped_release free;
    rep = studies::run_doe(d);
  }
  const field_data::Table t = field_data::Table::read_csv(rep.results_csv);
  py::dict out;
  out["columns"] = table_columns(t);
  out["order"] = t.columns();
  out["comments"] = t.comments();
  out["results_csv"] = rep.results_csv.string();
  out["failed"] = rep.failed;
  out["summary"] = rep.summary_text;
  return out;
}

py::object rsm(const std::string& csv_text, const std::vector<std::string>& factors,
               const std::vector<std::string>& responses) {
  const field_data::Table t = field_data::Table::parse_csv(csv_text, "table");
  studies::RsmSpec spec;
  spec.factors = factors;
  spec.responses = responses;
  const studies::RsmStudy s = studies::fit_rsm(t, spec);
  return to_python(studies::rsm_json(s, "ntsu " + studies::ntsu_version()));
}

/// The virtual cone-penetrometer test, as ntsu cone: the curve, and the files in out_dir.
py::dict cone(const std::string& set, const std::optional<std::string>& params_file, std::optional<double> bond_scale,
              std::optional<std::uint64_t> particles, std::optional<double> bed_height_mm,
              std::optional<std::vector<double>> bin_mm, std::optional<double> max_depth_mm, int threads,
              std::uint64_t seed, const std::string& out_dir) {
  studies::ConeOptions o;
  o.dem.set = set;
  if (params_file) o.dem.params_file = *params_file;
  o.dem.bond_scale = bond_scale;
  o.dem.particles = particles;
  o.dem.bed_height_mm = bed_height_mm;
  o.dem.bin_mm = bin_mm;
  o.dem.max_depth_mm = max_depth_mm;
  o.dem.threads = threads;
  o.seed = seed;
  o.out_dir = out_dir;
  o.progress = false;
  o.handle_signals = false;
  studies::ConeReport rep;
  {
    py::gil_scoped_release free;
    rep = studies::run_cone(o);
  }
  const auto array = [](const std::vector<double>& v) {
    return py::array_t<double>(static_cast<py::ssize_t>(v.size()), v.data());
  };
  py::dict out;
  out["depth_mm"] = array(rep.curve.depth_mm);
  out["ci_MPa"] = array(rep.curve.ci_MPa);
  out["ci_smoothed_MPa"] = array(rep.curve.ci_smoothed_MPa);
  out["reading_depth_mm"] = array(rep.curve.reading_depth_mm);
  out["reading_ci_MPa"] = array(rep.curve.reading_ci_MPa);
  out["mean_0_100mm_MPa"] = rep.curve.mean_0_100mm_MPa;
  out["summary"] = rep.summary_text;
  return out;
}

/// An accelerometer record processed as ntsu field does (no files): metrics, displacement, spectrum.
py::dict field(const std::string& path, std::optional<double> rate, const std::vector<std::string>& columns,
               const std::string& unit, double lowpass, double highpass,
               std::optional<std::pair<double, double>> window, std::optional<double> velocity) {
  studies::FieldOptions o;
  o.input = path;
  o.rate_Hz = rate;
  o.columns = columns;
  o.unit = unit;
  o.lowpass_Hz = lowpass;
  o.highpass_Hz = highpass;
  o.window_s = window;
  o.velocity_m_per_s = velocity;
  studies::FieldResult r;
  {
    py::gil_scoped_release free;
    r = studies::process_field(o);
  }
  const auto array = [](const std::vector<double>& v, double scale) {
    py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
    double* p = a.mutable_data();
    for (std::size_t i = 0; i < v.size(); ++i) p[i] = scale * v[i];
    return a;
  };
  py::dict out;
  out["summary"] = to_python(studies::field_json(r));
  out["time_s"] = array(r.time_s, 1.0);
  py::dict disp, spec;
  for (std::size_t c = 0; c < r.metrics.size() && c < r.displacement_m.size(); ++c) {
    disp[r.metrics[c].name.c_str()] = array(r.displacement_m[c], 1e3);
    if (c < r.spectrum_mm.size()) spec[r.metrics[c].name.c_str()] = array(r.spectrum_mm[c], 1.0);
  }
  out["displacement_mm"] = disp;
  out["spectrum_frequency_Hz"] = array(r.spectrum_frequency_Hz, 1.0);
  out["spectrum_mm"] = spec;
  return out;
}

std::string sensitivity(const std::optional<std::string>& factors_file, std::size_t samples, int bootstrap,
                        std::uint64_t sobol_seed, int jobs, bool second_order, const std::string& out_dir,
                        const py::kwargs& kw) {
  studies::SensitivityOptions o;
  if (factors_file) o.factors_file = *factors_file;
  o.sobol.samples = samples;
  o.sobol.bootstrap = bootstrap;
  o.sobol.seed = sobol_seed;
  o.sobol.jobs = jobs;
  o.sobol.second_order = second_order;
  o.base = run_args(kw).options();
  o.out_dir = out_dir;
  py::gil_scoped_release free;
  return studies::run_sensitivity(o);
}

std::string validate(const std::string& against, const std::optional<std::string>& results,
                     const std::vector<std::string>& field_files, const std::vector<std::string>& sim_dirs, int jobs,
                     const std::string& out_dir, const py::kwargs& kw) {
  if (against == "dem") {
    if (!results) throw InputError("results: validate(against='dem') needs a table of DEM-mode runs");
    if (!field_files.empty() || !sim_dirs.empty())
      throw InputError("field, sim: are for against='field'; against='dem' reads the DEM runs from results");
    studies::DemValidationOptions o;
    o.results = *results;
    o.base = run_args(kw).options();
    o.jobs = jobs;
    o.out_dir = out_dir;
    py::gil_scoped_release free;
    return studies::run_validate_against_dem(o).text;
  }
  if (against != "field") throw InputError("against: '" + against + "'; allowed: field, dem");
  if (results) throw InputError("results: is for against='dem'");
  if (sim_dirs.empty()) throw InputError("sim: validate(against='field') needs ntsu simulate output directories");
  studies::ValidateOptions o;
  for (const auto& f : field_files) o.field.emplace_back(f);
  for (const auto& d : sim_dirs) o.sim_dirs.emplace_back(d);
  o.out_dir = out_dir;
  py::gil_scoped_release free;
  return studies::run_validate(o);
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "ntsu's C++ core (use the package `ntsu`, not this module)";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const OutputError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    } catch (const std::exception& e) {
      PyErr_SetString(PyExc_RuntimeError, e.what());
    }
  });
  m.def("version", &studies::ntsu_version);
  m.def("metric_names", &studies::metric_names);
  m.def("simulate", &simulate);
  m.def("doe", &doe, py::arg("design"), py::arg("factors_file"), py::arg("samples"), py::arg("centre_points"),
        py::arg("design_seed"), py::arg("jobs"), py::arg("seed_per_run"), py::arg("out_dir"));
  m.def("cone", &cone, py::arg("set"), py::arg("params_file"), py::arg("bond_scale"), py::arg("particles"),
        py::arg("bed_height_mm"), py::arg("bin_mm"), py::arg("max_depth_mm"), py::arg("threads"), py::arg("seed"),
        py::arg("out_dir"));
  m.def("field", &field, py::arg("path"), py::arg("rate"), py::arg("columns"), py::arg("unit"), py::arg("lowpass"),
        py::arg("highpass"), py::arg("window"), py::arg("velocity"));
  m.def("sensitivity", &sensitivity, py::arg("factors_file"), py::arg("samples"), py::arg("bootstrap"),
        py::arg("sobol_seed"), py::arg("jobs"), py::arg("second_order"), py::arg("out_dir"));
  m.def("validate", &validate, py::arg("against"), py::arg("results"), py::arg("field_files"), py::arg("sim_dirs"),
        py::arg("jobs"), py::arg("out_dir"));
  m.def("rsm", &rsm, py::arg("csv_text"), py::arg("factors"), py::arg("responses"));
  m.def("default_unit_toml", [] { return std::string(field_data::builtin_unit_card_text()); });
  m.def("default_soil_toml", [](double ci) {
    studies::check_cone_index(ci, "cone_index");
    return field_data::format_soil_card(field_data::builtin_soil_for_cone_index(ci), "");
  });
  // the same validation as a card file's (raises ValueError naming the key and the allowed range)
  m.def("check_unit_toml", [](const std::string& text, const std::string& source) {
    const model::UnitParams u = field_data::parse_unit_card(text, source);
    std::string problems;
    for (const auto& p : u.validate()) problems += (problems.empty() ? "" : "\n") + source + ": " + p;
    if (!problems.empty()) throw InputError(problems);
  });
  m.def("check_soil_toml", [](const std::string& text, const std::string& source) {
    const soil_surrogate::SoilCard s = field_data::parse_soil_card(text, source);
    std::string problems;
    for (const auto& p : s.validate()) problems += (problems.empty() ? "" : "\n") + source + ": " + p;
    if (!problems.empty()) throw InputError(problems);
  });
}
