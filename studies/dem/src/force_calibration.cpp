#include "ntsu/dem_studies/force_calibration.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <cmath>
#include <sstream>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/bed_file.hpp"
#include "ntsu/field_data/cards.hpp"
#include "ntsu/field_data/dem_params.hpp"
#include "ntsu/field_data/files.hpp"
#include "ntsu/field_data/reference_data.hpp"
#include "ntsu/join.hpp"
#include "ntsu/model/row_unit.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/soil_surrogate/dem/dem_soil.hpp"
#include "ntsu/soil_surrogate/law_fit.hpp"
#include "ntsu/support/checkpoint.hpp"
#include "ntsu/support/interrupt.hpp"
#include "ntsu/support/jobs.hpp"
#include "ntsu/support/progress.hpp"

namespace ntsu::studies {
namespace fs = std::filesystem;
namespace dem = soil_surrogate::dem;
namespace ss = soil_surrogate;
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kLift_m = 0.10;        ///< bottom clearance of the bodies held clear of the soil
constexpr double kEntryStart_m = 0.005; ///< a test's body starts this far above the mean surface

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

const char* part_key(ss::SoilPart p) {
  switch (p) {
    case ss::SoilPart::opener: return "opener";
    case ss::SoilPart::gauge_wheel: return "gauge_wheels";
    case ss::SoilPart::press_wheel: return "press_wheel";
  }
  return "?";
}

std::size_t body_index(ss::SoilPart p) {
  switch (p) {
    case ss::SoilPart::opener: return static_cast<std::size_t>(model::SoilBody::opener);
    case ss::SoilPart::gauge_wheel: return static_cast<std::size_t>(model::SoilBody::gauge_wheels);
    case ss::SoilPart::press_wheel: return static_cast<std::size_t>(model::SoilBody::press_wheel);
  }
  return 0;
}

/// One tool test: a body's bottom depth below the mean surface as a function of the travel.
struct ToolSpec {
  std::string name;  ///< file stem: opener_d25_v1.94
  ss::SoilPart part = ss::SoilPart::opener;
  double depth_m = 0.0;  ///< the steady depth (the deepest one of a loading pass)
  double speed_m_per_s = 0.0;
  bool loading_pass = false;
  double entry_m = 0.0, settle_m = 0.0, travel_m = 0.0;
  /// the discs roll as the unit card says; the wheels roll freely (driven by the particle torques),
  /// as a gauge or press wheel does, so that their draft is a rolling resistance
  std::string rolling = "prescribed";
  [[nodiscard]] double total_m() const { return loading_pass ? 2.0 * travel_m : entry_m + settle_m + travel_m; }
  /// depth of the bottom below the mean surface after travelling s (negative: above)
  [[nodiscard]] double depth_at(double s) const {
    if (loading_pass) {  // down over travel_m, back up over travel_m
      const double f = s <= travel_m ? s / travel_m : std::max(0.0, 2.0 - s / travel_m);
      return -kEntryStart_m + (depth_m + kEntryStart_m) * f;
    }
    return -kEntryStart_m + (depth_m + kEntryStart_m) * std::min(1.0, s / entry_m);
  }
  [[nodiscard]] double depth_rate_at(double s) const {  // d(depth)/d(travel)
    if (loading_pass) return (depth_m + kEntryStart_m) / travel_m * (s <= travel_m ? 1.0 : -1.0);
    return s < entry_m ? (depth_m + kEntryStart_m) / entry_m : 0.0;
  }
  [[nodiscard]] Json json() const {
    return {{"part", part_key(part)},   {"depth_m", depth_m},    {"speed_m_per_s", speed_m_per_s},
            {"loading_pass", loading_pass}, {"entry_m", entry_m}, {"settle_m", settle_m}, {"travel_m", travel_m},
            {"rolling", rolling}};
  }
};

struct Sample {
  double travel_m, depth_m, vertical_N, draft_N;
};

struct ToolResult {
  double vertical_mean_N = 0, vertical_sd_N = 0, draft_mean_N = 0, draft_sd_N = 0;
  std::size_t samples = 0;  ///< coupling intervals averaged
  double wall_s = 0.0;
  std::uint64_t particle_steps = 0;
  std::vector<Sample> series;  ///< every interval (for the loading pass)
};

/// The bodies' states after travelling s: the tested one at its depth, the others clear above the
/// surface; all at the tested body's x, so that the moving patch spans only one body's length.
model::BodyStates states_at(const ToolSpec& t, const model::SoilBodies& g, double s) {
  model::BodyStates st{};
  const std::size_t tested = body_index(t.part);
  for (std::size_t b = 0; b < model::kSoilBodies; ++b) {
    model::BodyState& x = st[b];
    x.x_m = s;
    x.vx_m_per_s = t.speed_m_per_s;
    const double bottom = b == tested ? -t.depth_at(s) : kLift_m;
    x.y_m = bottom + g[b].reference_above_bottom_m;
    x.vy_m_per_s = b == tested ? -t.depth_rate_at(s) * t.speed_m_per_s : 0.0;
    x.angular_velocity_rad_per_s = g[b].radius_m > 0.0 ? -t.speed_m_per_s / g[b].radius_m : 0.0;
  }
  return st;
}

ToolResult run_tool(const dem::Bed& bed, const model::UnitParams& unit_in, const ToolSpec& t, const ForceCalibrationOptions& o,
                    int threads, const SignalGuard& signals, bool& interrupted, const std::function<void(double)>& progress) {
  model::UnitParams unit = unit_in;
  unit.press_wheel.enabled = unit_in.press_wheel.enabled && t.part == ss::SoilPart::press_wheel;
  unit.dem.rolling = t.rolling;
  const model::SoilBodies g = model::soil_body_geometry(unit);
  dem::DemSoilSettings ds;
  ds.coupling_interval_s = o.coupling_interval_s;
  ds.dem_step_s = o.dem_step_s;
  ds.threads = threads;
  ds.velocity_m_per_s = t.speed_m_per_s;
  ds.duration_s = t.total_m() / t.speed_m_per_s;
  dem::DemSoil soil(bed, unit, ds);
  soil.start(states_at(t, g, 0.0));
  const std::size_t n = soil.path_points();
  const std::size_t intervals = static_cast<std::size_t>(std::ceil(ds.duration_s / ds.coupling_interval_s - 1e-9));
  std::vector<model::BodyStates> path(n);
  ToolResult r;
  const auto t0 = Clock::now();
  const std::size_t tested = body_index(t.part);
  double sv = 0, svv = 0, sh = 0, shh = 0;
  for (std::size_t k = 0; k < intervals; ++k) {
    const double ta = static_cast<double>(k) * ds.coupling_interval_s;
    for (std::size_t i = 0; i < n; ++i)
      path[i] = states_at(t, g, t.speed_m_per_s * (ta + static_cast<double>(i + 1) * ds.coupling_interval_s / static_cast<double>(n)));
    const model::BodyLoads l = soil.advance(ta, ta + ds.coupling_interval_s, path);
    const double s = t.speed_m_per_s * (ta + ds.coupling_interval_s);
    const Sample smp{s, t.depth_at(s), l[tested].fy_N, -l[tested].fx_N};
    r.series.push_back(smp);
    if (!t.loading_pass && s > t.entry_m + t.settle_m) {
      sv += smp.vertical_N;
      svv += smp.vertical_N * smp.vertical_N;
      sh += smp.draft_N;
      shh += smp.draft_N * smp.draft_N;
      ++r.samples;
    }
    if (k % 10 == 0) progress(static_cast<double>(k) / static_cast<double>(intervals));
    if (signals.triggered()) {
      interrupted = true;
      return r;
    }
  }
  if (r.samples > 0) {
    const double m = static_cast<double>(r.samples);
    r.vertical_mean_N = sv / m;
    r.draft_mean_N = sh / m;
    r.vertical_sd_N = r.samples > 1 ? std::sqrt(std::max(0.0, (svv - sv * sv / m) / (m - 1.0))) : 0.0;
    r.draft_sd_N = r.samples > 1 ? std::sqrt(std::max(0.0, (shh - sh * sh / m) / (m - 1.0))) : 0.0;
  }
  r.wall_s = seconds_since(t0);
  r.particle_steps = soil.counters().particle_steps;
  return r;
}

Json result_json(const ToolResult& r, bool with_series) {
  Json j = {{"vertical_mean_N", r.vertical_mean_N}, {"vertical_sd_N", r.vertical_sd_N}, {"draft_mean_N", r.draft_mean_N},
            {"draft_sd_N", r.draft_sd_N},           {"samples", r.samples},           {"wall_s", r.wall_s},
            {"particle_steps", r.particle_steps}};
  if (with_series) {
    Json s = Json::array();
    for (const auto& x : r.series) s.push_back({x.travel_m, x.depth_m, x.vertical_N, x.draft_N});
    j["series"] = s;  // travel_m, depth_m, vertical_N, draft_N per coupling interval
  }
  return j;
}

std::optional<ToolResult> reuse(const fs::path& file, const Json& inputs) {
  const std::optional<Json> j = read_finished_record(file, inputs, "tool-test record");
  if (!j) return std::nullopt;
  try {
    const Json& x = j->at("result");
    ToolResult r;
    r.vertical_mean_N = x.at("vertical_mean_N").get<double>();
    r.vertical_sd_N = x.at("vertical_sd_N").get<double>();
    r.draft_mean_N = x.at("draft_mean_N").get<double>();
    r.draft_sd_N = x.at("draft_sd_N").get<double>();
    r.samples = x.at("samples").get<std::size_t>();
    r.wall_s = x.at("wall_s").get<double>();
    r.particle_steps = x.at("particle_steps").get<std::uint64_t>();
    if (x.contains("series"))
      for (const auto& s : x.at("series")) r.series.push_back({s.at(0), s.at(1), s.at(2), s.at(3)});
    return r;
  } catch (const std::exception&) {
    return std::nullopt;  // a damaged or foreign record is redone
  }
}

std::vector<std::string> check_list(const std::vector<double>& v, const char* option, double lo, double hi, const char* unit) {
  std::vector<std::string> p;
  if (v.empty()) p.push_back(fmt::format("{}: give at least one value", option));
  for (double x : v)
    if (!(std::isfinite(x) && x > lo && x <= hi)) p.push_back(fmt::format("{}: every value must be in ({}, {}] {} (got {})", option, lo, hi, unit, x));
  return p;
}

}  // namespace

ForceCalibrationReport run_force_calibration(const ForceCalibrationOptions& o) {
  // ---- everything checked before any work
  std::vector<std::string> problems;
  if (!o.bed_file) problems.push_back("--bed: required with --forces: the bed the tool tests run in (ntsu bed --out FILE)");
  if (o.report_dir.empty()) problems.push_back("--report: required with --forces: the directory that keeps every tool test");
  for (auto& p : check_list(o.depths_mm, "--depths", 0.0, 150.0, "mm")) problems.push_back(p);
  for (auto& p : check_list(o.speeds_m_per_s, "--speeds", 0.0, 10.0, "m/s")) problems.push_back(p);
  if (o.wheels)
    for (auto& p : check_list(o.sinkages_mm, "--sinkages", 0.0, 100.0, "mm")) problems.push_back(p);
  if (!(std::isfinite(o.settle_m) && o.settle_m >= 0.0 && o.settle_m <= 5.0))
    problems.push_back(fmt::format("--settle-travel: must be in [0, 5] m (got {})", o.settle_m));
  if (!(std::isfinite(o.travel_m) && o.travel_m > 0.0 && o.travel_m <= 20.0))
    problems.push_back(fmt::format("--travel: must be in (0, 20] m (got {})", o.travel_m));
  if (o.threads < 0) problems.push_back(fmt::format("--threads: must be >= 0 (0: every core) (got {})", o.threads));
  if (!problems.empty()) throw InputError(join_lines(problems));

  const field_data::BedFile bedf = field_data::read_bed_file(*o.bed_file);
  const std::string set = o.set.value_or(bedf.bed.set);
  if (set.rfind("file:", 0) != 0) field_data::check_bed_params(bedf, field_data::soil_set_params(set), set, *o.bed_file);
  // the uncalibrated built-in cards: the DEM's laws come from the DEM, not from the published fit
  constexpr field_data::CardSet kStart = field_data::CardSet::uncalibrated;
  const model::UnitParams unit = o.unit_card ? field_data::load_unit_card(*o.unit_card) : field_data::builtin_unit(kStart);
  if (auto p = unit.validate(); !p.empty()) throw InputError(join_lines(p));
  std::optional<double> level_MPa;
  if (set.rfind("file:", 0) != 0) level_MPa = field_data::set_bond_scale(set).target_MPa;
  if (!o.base_card && !level_MPa)
    throw InputError("--base-card: required for a bed made from a parameter file (no study level to take the card of)");
  const ss::SoilCard base = o.base_card ? field_data::load_soil_card(*o.base_card) : field_data::builtin_soil_for_cone_index(*level_MPa, kStart);
  const model::SoilBodies bodies = model::soil_body_geometry(unit);
  const double max_depth_mm = *std::max_element(o.depths_mm.begin(), o.depths_mm.end());
  if (max_depth_mm * 1e-3 > 0.8 * bodies[0].radius_m)
    throw InputError(fmt::format("--depths: the deepest ({} mm) must be within 0.8 of the disc radius ({:.0f} mm)", max_depth_mm,
                                 bodies[0].radius_m * 1e3));
  const double surface_mm = bedf.bed.surface_m * 1e3;
  if (max_depth_mm > surface_mm - 20.0)
    throw InputError(fmt::format("--depths: the deepest ({} mm) must leave 20 mm of the bed ({:.1f} mm deep) below it", max_depth_mm,
                                 surface_mm));
  const dem::StepLimit limit = dem::dem_step_limit(bedf.bed.params);
  if (!(o.dem_step_s > 0.0 && o.dem_step_s <= limit.step_s))
    throw InputError(fmt::format("--dem-step: must be in (0, {:.3g}] s for this bed ({} limit) (got {})", limit.step_s, limit.reason,
                                 o.dem_step_s));
  const double ratio = o.coupling_interval_s / o.dem_step_s;
  if (!(o.coupling_interval_s > 0.0 && std::abs(ratio - std::round(ratio)) < 1e-9 * ratio && ratio >= 1.0))
    throw InputError(fmt::format("--coupling-interval: must be > 0 and a whole number of DEM steps ({} s) (got {})", o.dem_step_s,
                                 o.coupling_interval_s));
  check_output_directory(o.report_dir);
  if (o.out_card) check_output_directory(o.out_card->parent_path().empty() ? fs::path(".") : o.out_card->parent_path());
  const int threads = resolve_jobs(o.threads);

  // ---- the tests
  std::vector<ToolSpec> specs;
  for (double v : o.speeds_m_per_s)
    for (double d : o.depths_mm) {
      ToolSpec t;
      t.name = fmt::format("opener_d{:g}_v{:g}", d, v);
      t.depth_m = d * 1e-3;
      t.speed_m_per_s = v;
      t.rolling = unit.dem.rolling;
      t.entry_m = std::max(0.05, 2.0 * (t.depth_m + kEntryStart_m));
      t.settle_m = o.settle_m;
      t.travel_m = o.travel_m;
      specs.push_back(t);
    }
  std::vector<double> speeds = o.speeds_m_per_s;
  std::sort(speeds.begin(), speeds.end());
  const double middle_speed = speeds[speeds.size() / 2];
  if (o.wheels)
    for (ss::SoilPart part : {ss::SoilPart::gauge_wheel, ss::SoilPart::press_wheel}) {
      if (!bodies[body_index(part)].present) continue;
      for (double z : o.sinkages_mm) {
        ToolSpec t;
        t.name = fmt::format("{}_z{:g}_v{:g}", part_key(part), z, middle_speed);
        t.part = part;
        t.rolling = "driven";
        t.depth_m = z * 1e-3;
        t.speed_m_per_s = middle_speed;
        t.entry_m = std::max(0.05, 2.0 * (t.depth_m + kEntryStart_m));
        t.settle_m = o.settle_m;
        t.travel_m = o.travel_m;
        specs.push_back(t);
      }
    }
  if (o.loading_pass) {
    ToolSpec t;
    t.name = fmt::format("opener_loading_pass_d{:g}_v{:g}", max_depth_mm, middle_speed);
    t.depth_m = max_depth_mm * 1e-3;
    t.speed_m_per_s = middle_speed;
    t.rolling = unit.dem.rolling;
    t.loading_pass = true;
    t.travel_m = std::max(o.travel_m, 2.0 * (t.depth_m + kEntryStart_m));
    specs.push_back(t);
  }

  const std::string unit_text = o.unit_card ? field_data::read_text_file(*o.unit_card, "unit card")
                                            : std::string(field_data::builtin_unit_card_text(kStart));
  const Json common = {{"bed_sha256", bedf.sha256}, {"set", set},
                       {"unit_card", o.unit_card ? o.unit_card->string() : std::string("built in")},
                       {"unit_card_sha256", field_data::sha256_hex(unit_text)},
                       {"coupling_interval_s", o.coupling_interval_s}, {"dem_step_s", o.dem_step_s}};
  const fs::path tests_dir = o.report_dir / "tests";
  const SignalGuard signals(o.handle_signals);
  ProgressBar bar("ntsu calibrate --forces", o.progress);
  const auto t0 = Clock::now();
  std::vector<ToolResult> results(specs.size());
  std::size_t ran = 0, reused = 0;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const ToolSpec& t = specs[i];
    Json inputs = common;
    inputs["test"] = t.json();
    const fs::path record = tests_dir / (t.name + ".json");
    if (auto r = reuse(record, inputs)) {
      results[i] = std::move(*r);
      ++reused;
      continue;
    }
    bool interrupted = false;
    const auto progress = [&](double f) {
      if (bar.enabled())
        bar.update((static_cast<double>(i) + f) / static_cast<double>(specs.size()),
                   fmt::format("test {} of {}: {}", i + 1, specs.size(), t.name));
    };
    results[i] = run_tool(bedf.bed, unit, t, o, threads, signals, interrupted, progress);
    if (interrupted) {
      bar.finish();
      return {fmt::format("ntsu calibrate --forces: interrupted in test {} of {} ({}); {} finished tests are kept in {}\n"
                          "  continue with the same command\n",
                          i + 1, specs.size(), t.name, i, tests_dir.string()),
              true, {}};
    }
    Json rec = {{"ntsu_version", ntsu_version()}, {"inputs", inputs}, {"status", "ok"},
                {"result", result_json(results[i], t.loading_pass)}};
    field_data::write_files_atomically(tests_dir, {{t.name + ".json", rec.dump(1) + "\n"}});
    ++ran;
  }
  bar.finish();

  // ---- the fit
  std::vector<ss::ToolPoint> points;
  std::vector<std::size_t> point_spec;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    if (specs[i].loading_pass) continue;
    points.push_back({specs[i].part, specs[i].depth_m, specs[i].speed_m_per_s, results[i].vertical_mean_N, results[i].draft_mean_N,
                      results[i].vertical_sd_N});
    point_spec.push_back(i);
  }
  std::vector<ss::LawFit> fits;
  fits.push_back(ss::fit_law("opener", points, base, bodies));
  bool wheel_points = false;
  for (const auto& p : points) wheel_points = wheel_points || p.part != ss::SoilPart::opener;
  if (wheel_points) fits.push_back(ss::fit_law("wheel", points, base, bodies));
  ss::SoilCard card = ss::apply_fits(base, fits);
  // the fluctuation about the steady force: the card's heterogeneity (its correlation length is
  // kept: a test's travel is too short to measure it)
  const ss::FluctuationFit fluct = ss::fit_fluctuation(points);
  if (fluct.tests > 0) card.heterogeneity.coefficient_of_variation = fluct.cv;
  const double wall = seconds_since(t0);

  // ---- the report
  std::string csv = fmt::format("# ntsu {} calibrate --forces; bed {} (sha256 {}), set {}\n", ntsu_version(), o.bed_file->string(),
                                bedf.sha256, set);
  csv += "test,part,depth_mm,speed_m_per_s,vertical_N,vertical_sd_N,draft_N,draft_sd_N,samples,law_vertical_N,law_draft_N,"
         "base_vertical_N,base_draft_N\n";
  for (std::size_t k = 0; k < points.size(); ++k) {
    const ToolSpec& t = specs[point_spec[k]];
    const ToolResult& r = results[point_spec[k]];
    const ss::SoilReaction law = ss::steady_law(card, bodies, points[k]), was = ss::steady_law(base, bodies, points[k]);
    csv += fmt::format("{},{},{:g},{:g},{:.6g},{:.6g},{:.6g},{:.6g},{},{:.6g},{:.6g},{:.6g},{:.6g}\n", t.name, part_key(t.part),
                       t.depth_m * 1e3, t.speed_m_per_s, r.vertical_mean_N, r.vertical_sd_N, r.draft_mean_N, r.draft_sd_N, r.samples,
                       law.vertical_N, law.horizontal_N, was.vertical_N, was.horizontal_N);
  }
  // the fitted law on a 1 mm grid for each tested part and speed (the plots' curves)
  std::string curve_csv = fmt::format("# ntsu {} calibrate --forces: the fitted law\npart,speed_m_per_s,depth_mm,law_vertical_N,law_draft_N\n",
                                      ntsu_version());
  {
    std::vector<std::pair<ss::SoilPart, double>> combos;
    std::vector<double> deepest;
    for (const auto& p : points) {
      const auto it = std::find(combos.begin(), combos.end(), std::pair{p.part, p.speed_m_per_s});
      if (it == combos.end()) {
        combos.emplace_back(p.part, p.speed_m_per_s);
        deepest.push_back(p.depth_m);
      } else {
        double& d = deepest[static_cast<std::size_t>(it - combos.begin())];
        d = std::max(d, p.depth_m);
      }
    }
    for (std::size_t c = 0; c < combos.size(); ++c)
      for (int mm = 1; mm <= static_cast<int>(std::ceil(deepest[c] * 1e3 - 1e-9)); ++mm) {
        const auto [part, v] = combos[c];
        const ss::SoilReaction law = ss::steady_law(card, bodies, {part, mm * 1e-3, v, 0.0, 0.0});
        curve_csv += fmt::format("{},{:g},{},{:.6g},{:.6g}\n", part_key(part), v, mm, law.vertical_N, law.horizontal_N);
      }
  }
  std::string pass_csv;
  Json hysteresis = Json::array();
  for (std::size_t i = 0; i < specs.size(); ++i) {
    if (!specs[i].loading_pass) continue;
    pass_csv = fmt::format("# ntsu {} calibrate --forces: the opener's loading and unloading pass ({})\n"
                           "travel_m,depth_mm,phase,vertical_N,draft_N,law_vertical_N\n",
                           ntsu_version(), specs[i].name);
    for (const auto& s : results[i].series) {
      const bool down = s.travel_m <= specs[i].travel_m;
      const double law = s.depth_m > 0.0 ? ss::steady_law(card, bodies, {ss::SoilPart::opener, s.depth_m, specs[i].speed_m_per_s, 0, 0}).vertical_N : 0.0;
      pass_csv += fmt::format("{:.5f},{:.3f},{},{:.6g},{:.6g},{:.6g}\n", s.travel_m, s.depth_m * 1e3, down ? "loading" : "unloading",
                              s.vertical_N, s.draft_N, law);
    }
    // the force at the same depth on the way down and on the way up (mean within +-2.5 mm)
    for (double d : o.depths_mm) {
      double sd = 0, su = 0;
      int nd = 0, nu = 0;
      for (const auto& s : results[i].series) {
        if (std::abs(s.depth_m * 1e3 - d) > 2.5) continue;
        if (s.travel_m <= specs[i].travel_m) { sd += s.vertical_N; ++nd; } else { su += s.vertical_N; ++nu; }
      }
      if (nd && nu) hysteresis.push_back({{"depth_mm", d}, {"loading_N", sd / nd}, {"unloading_N", su / nu}});
    }
  }

  std::string text = fmt::format("ntsu calibrate --forces: bed {} (set {}, {} particles), {} tool tests ({} run now, {} reused), {:.0f} s\n",
                                 o.bed_file->string(), set, bedf.bed.positions.size(), specs.size(), ran, reused, wall);
  text += "  test                               vertical (N)     draft (N)   law: vertical  draft\n";
  for (std::size_t k = 0; k < points.size(); ++k) {
    const ToolSpec& t = specs[point_spec[k]];
    const ToolResult& r = results[point_spec[k]];
    const ss::SoilReaction law = ss::steady_law(card, bodies, points[k]);
    text += fmt::format("  {:32s} {:7.1f} +- {:5.1f} {:7.1f} +- {:5.1f}  {:7.1f} {:7.1f}\n", t.name, r.vertical_mean_N, r.vertical_sd_N,
                        r.draft_mean_N, r.draft_sd_N, law.vertical_N, law.horizontal_N);
  }
  Json fits_json = Json::array();
  for (const auto& f : fits) {
    text += fmt::format("  {} law: vertical rms {:.1f} N (R^2 {:.3f}), draft rms {:.1f} N (R^2 {:.3f}); residual depth exponent {:+.2f}\n",
                        f.law, f.vertical_rms_N, f.vertical_r2, f.draft_rms_N, f.draft_r2, f.vertical_depth_exponent_residual);
    Json cj = Json::array();
    for (const auto& c : f.coefficients) {
      text += fmt::format("    {} = {:.5g}{}\n", c.key, c.value,
                          c.fitted ? fmt::format(" (se {:.2g})", c.standard_error) : std::string(" (kept: one speed only)"));
      cj.push_back({{"key", c.key}, {"value", c.value}, {"standard_error", std::isfinite(c.standard_error) ? Json(c.standard_error) : Json()},
                    {"fitted", c.fitted}});
    }
    fits_json.push_back({{"law", f.law}, {"coefficients", cj}, {"vertical_rms_N", f.vertical_rms_N}, {"draft_rms_N", f.draft_rms_N},
                         {"vertical_r2", std::isfinite(f.vertical_r2) ? Json(f.vertical_r2) : Json()},
                         {"draft_r2", std::isfinite(f.draft_r2) ? Json(f.draft_r2) : Json()},
                         {"vertical_depth_exponent_residual", f.vertical_depth_exponent_residual}});
  }
  if (fluct.tests == 0)
    text += fmt::format("  opener force fluctuation: no opener test has a positive force; heterogeneity kept from the base card (cv {:.5g})\n",
                        base.heterogeneity.coefficient_of_variation);
  else
    text += fmt::format("  opener force fluctuation: cv {:.4f} (sd = cv x mean force, least squares over {} opener tests, whose own sd / mean "
                        "run from {:.3f} to {:.3f}; rms {:.1f} N)\n"
                        "    heterogeneity.coefficient_of_variation = {:.5g} (the base card's: {:.5g}); correlation_length_m = {:g} kept "
                        "(the tests' {:g} m of travel cannot measure it)\n",
                        fluct.cv, fluct.tests, fluct.cv_min, fluct.cv_max, fluct.rms_N, fluct.cv,
                        base.heterogeneity.coefficient_of_variation, base.heterogeneity.correlation_length_m, o.travel_m);
  for (const auto& h : hysteresis)
    text += fmt::format("  loading pass at {:g} mm: {:.1f} N going down, {:.1f} N coming up\n", h["depth_mm"].get<double>(),
                        h["loading_N"].get<double>(), h["unloading_N"].get<double>());

  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "calibrate --forces";
  j["bed"] = {{"file", o.bed_file->string()}, {"sha256", bedf.sha256}, {"set", set}, {"particles", bedf.bed.positions.size()},
              {"surface_m", bedf.bed.surface_m}};
  j["inputs"] = common;
  j["base_card"] = o.base_card ? o.base_card->string() : std::string("built in (") + base.name + ")";
  j["options"] = {{"depths_mm", o.depths_mm}, {"speeds_m_per_s", o.speeds_m_per_s}, {"sinkages_mm", o.wheels ? Json(o.sinkages_mm) : Json()},
                  {"settle_m", o.settle_m}, {"travel_m", o.travel_m}, {"loading_pass", o.loading_pass}};
  j["fits"] = fits_json;
  j["fluctuation"] = {{"coefficient_of_variation", fluct.tests ? Json(fluct.cv) : Json()}, {"opener_tests", fluct.tests}, {"rms_N", fluct.rms_N},
                      {"test_cv_min", fluct.cv_min}, {"test_cv_max", fluct.cv_max},
                      {"base_coefficient_of_variation", base.heterogeneity.coefficient_of_variation},
                      {"correlation_length_m", base.heterogeneity.correlation_length_m}};
  j["loading_pass"] = hysteresis;
  j["wall_time_s"] = wall;

  std::vector<std::pair<std::string, std::string>> files = {
      {"forces.csv", csv}, {"law_curves.csv", curve_csv}, {"force_fit.json", j.dump(2) + "\n"}};
  if (!pass_csv.empty()) files.emplace_back("loading_pass.csv", pass_csv);
  field_data::write_files_atomically(o.report_dir, files);
  text += fmt::format("  wrote {}/forces.csv, law_curves.csv, force_fit.json{}\n", o.report_dir.string(), pass_csv.empty() ? "" : ", loading_pass.csv");
  if (o.out_card) {
    card.status = "DEM tool tests";
    card.provenance = fmt::format(
        "ntsu {} calibrate --forces: opener{} law coefficients fitted to {} steady tool tests in bed {} (sha256 {}, set {}); "
        "{}; profile, correlation length and other coefficients from {}; report {}",
        ntsu_version(), wheel_points ? " and wheel" : "", points.size(), o.bed_file->filename().string(), bedf.sha256.substr(0, 16), set,
        fluct.tests ? fmt::format("heterogeneity cv from the opener's force fluctuation in {} of them", fluct.tests)
                    : std::string("heterogeneity cv from the base card (no opener test to fit it)"),
        j["base_card"].get<std::string>(), o.report_dir.string());
    if (auto p = card.validate(); !p.empty()) {
      const std::string why = "the fitted card is outside the card's ranges, so it was not written:\n  " + join(p, "\n  ");
      return {text + "  " + why + "\n", false, why};
    }
    const fs::path dir = o.out_card->parent_path().empty() ? fs::path(".") : o.out_card->parent_path();
    field_data::write_files_atomically(dir, {{o.out_card->filename().string(),
                                              field_data::format_soil_card(card, "Written by ntsu calibrate --forces")}});
    text += fmt::format("  wrote the soil card {}\n", o.out_card->string());
  }
  return {text, false, {}};
}

}  // namespace ntsu::studies
