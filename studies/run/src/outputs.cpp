#include "ntsu/run/outputs.hpp"
#include "ntsu/run/channels.hpp"
#include "ntsu/field_data/table.hpp"
#include "ntsu/support/jobs.hpp"

#include <fmt/format.h>
#include <gsl/gsl_cdf.h>
#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <optional>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <vector>

#ifndef NTSU_VERSION
#define NTSU_VERSION "0.0.0"
#endif

namespace ntsu::studies {
namespace fs = std::filesystem;

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

std::string provenance_lines(const Json& inputs, std::uint64_t seed) {
  return fmt::format("# ntsu {} simulate; seed {}\n# inputs: {}\n", ntsu_version(), seed,
                     inputs.dump());
}

/// Columns of timeseries.csv: time, then every channel.
std::size_t timeseries_columns() { return channels().size() + 1; }

/// timeseries.csv's provenance and header lines.
std::string timeseries_head(const Json& inputs, std::uint64_t seed) {
  std::string out = provenance_lines(inputs, seed);
  out += "time_s";
  for (const Channel& c : channels()) (out += ',') += c.column;
  out += '\n';
  return out;
}

/// Sample i's cells as written: the time, then each channel in its unit.
void row_values(const TimeSeries& s, std::size_t i, double* v) {
  v[0] = s.time_s[i] * 1.0;
  std::size_t k = 1;
  for (const Channel& c : channels()) v[k++] = (s.*(c.series))[i] * c.scale;
}

/// Appends rows of timeseries_columns() values each, as CSV lines: each cell formatted on the stack
/// (%.10g, by the one number formatter), then appended.
void append_rows(std::string& out, const double* values, std::size_t rows) {
  const std::size_t columns = timeseries_columns();
  char cell[48];
  for (std::size_t i = 0; i < rows; ++i) {
    const double* v = values + i * columns;
    out.append(cell, field_data::format_g10(v[0], cell));
    for (std::size_t k = 1; k < columns; ++k) {
      cell[0] = ',';
      out.append(cell, field_data::format_g10(v[k], cell + 1));
    }
    out += '\n';
  }
}

/// Room for n rows: a %.10g cell is at most 17 characters with its comma, most are 11-13.
std::size_t rows_capacity(std::size_t n) { return n * timeseries_columns() * 18; }

std::string timeseries_csv(const RunResult& r, const Json& inputs, std::uint64_t seed) {
  std::string out = timeseries_head(inputs, seed);
  const TimeSeries& s = r.series;
  // one allocation for the whole table (a 100 s run is 20 MB)
  out.reserve(out.size() + rows_capacity(s.size()));
  std::vector<double> row(timeseries_columns());
  for (std::size_t i = 0; i < s.size(); ++i) {
    row_values(s, i, row.data());
    append_rows(out, row.data(), 1);
  }
  return out;
}

std::string events_csv(const RunResult& r, const Json& inputs, std::uint64_t seed) {
  std::string out = provenance_lines(inputs, seed);
  out += "time_s,event,approach_velocity_m_per_s,peak_force_N,link_angle_deg,arm_angle_deg\n";
  for (const EventRecord& e : r.events) {
    fmt::format_to(std::back_inserter(out), "{:.10g},{},{:.6g},{:.6g},{:.6g},{:.6g}\n", e.time_s,
                   e.name(), e.approach_velocity_m_per_s, e.peak_force_N,
                   e.link_angle_rad * kRadToDeg, e.arm_angle_rad * kRadToDeg);
  }
  return out;
}

/// Nearest existing ancestor of p (p itself if it exists).
fs::path existing_ancestor(fs::path p) {
  std::error_code ec;
  p = fs::absolute(p, ec);
  while (!p.empty() && !fs::exists(p, ec)) {
    if (p == p.parent_path()) break;
    p = p.parent_path();
  }
  return p;
}

}  // namespace

std::string ntsu_version() { return NTSU_VERSION; }

void check_output_directory(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) {
    throw OutputError("output directory " + dir.string() + ": exists and is not a directory");
  }
  const fs::path base = existing_ancestor(dir);
  if (base.empty() || !fs::is_directory(base, ec)) {
    throw OutputError("output directory " + dir.string() + ": cannot be created (" +
                      base.string() + " is not a directory)");
  }
  // Probe: create and remove a file where the first new component (or the files) will go.
  const fs::path probe = base / fmt::format(".ntsu-probe-{}", static_cast<long>(::getpid()));
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int err = errno;
    throw OutputError("output directory " + dir.string() + ": not writable (" + base.string() +
                      " does not accept new files: " + std::strerror(err) + ")");
  }
  ::close(fd);
  fs::remove(probe, ec);
}

Json settings_json(const RunSettings& s) {
  Json j;
  j["soil_model"] = s.soil_model;
  j["velocity_m_per_s"] = s.velocity_m_per_s;
  j["ssc_N_per_mm"] = s.ssc_N_per_mm ? Json(*s.ssc_N_per_mm) : Json("unit card");
  j["contact_law"] = s.contact_law ? Json(*s.contact_law) : Json("unit card");
  j["duration_s"] = s.duration_s;
  j["settle_s"] = s.settle_s;
  j["seed"] = s.seed;
  j["roughness"] = s.roughness;
  j["heterogeneity"] = s.heterogeneity;
  j["integrator"] = s.integrator;
  j["sample_rate_Hz"] = s.sample_rate_Hz;
  j["relative_tolerance"] = s.relative_tolerance;
  j["max_step_s"] = s.max_step_s;
  return j;
}

Json metrics_json(const RunMetrics& m) {
  Json j;
  j["seeding_intensity_mm"] = m.seeding_intensity_mm;
  j["vertical_force_N"] = m.vertical_force_N;
  j["max_amplitude_mm"] = m.max_amplitude_mm;
  j["main_frequency_Hz"] = m.main_frequency_Hz;
  j["window_length_s"] = m.window_length_s;
  j["frequency_resolution_Hz"] = m.frequency_resolution_Hz;
  j["max_amplitude_interp_mm"] = m.max_amplitude_interp_mm;
  j["main_frequency_interp_Hz"] = m.main_frequency_interp_Hz;
  j["furrow_depth_mm"] = m.furrow_depth_mm;
  j["furrow_depth_cv"] = m.furrow_depth_cv;
  j["vertical_force_std_N"] = m.vertical_force_std_N;
  j["draft_force_N"] = m.draft_force_N;
  j["opener_vertical_force_N"] = m.opener_vertical_force_N;
  j["gauge_wheel_force_N"] = m.gauge_wheel_force_N;
  j["press_wheel_force_N"] = m.press_wheel_force_N;
  j["impacts"] = m.impacts;
  j["impact_rate_per_s"] = m.impact_rate_per_s;
  j["lower_stop_impacts"] = m.lower_stop_impacts;
  j["peak_contact_force_N"] = m.peak_contact_force_N;
  j["time_on_stop_fraction"] = m.time_on_stop_fraction;
  j["gauge_wheel_contact_fraction"] = m.gauge_wheel_contact_fraction;
  j["frame_acceleration_rms_m_per_s2"] = m.frame_acceleration_rms_m_per_s2;
  return j;
}

Json replicate_statistics(const std::vector<RunMetrics>& runs) {
  std::vector<Json> each;
  for (const RunMetrics& m : runs) each.push_back(metrics_json(m));
  return replicate_statistics(each);
}

Json replicate_statistics(const std::vector<Json>& each) {
  Json j;
  j["count"] = each.size();
  const double n = static_cast<double>(each.size());
  const bool spread = each.size() > 1;
  const double t = spread ? gsl_cdf_tdist_Pinv(0.975, n - 1.0) : NAN;
  for (const std::string& name : metric_names()) {
    double sum = 0.0, lo = INFINITY, hi = -INFINITY;
    for (const Json& e : each) {
      const double v = e[name].get<double>();
      sum += v;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    const double mean = sum / n;
    double ss = 0.0;
    for (const Json& e : each) ss += (e[name].get<double>() - mean) * (e[name].get<double>() - mean);
    const double sd = spread ? std::sqrt(ss / (n - 1.0)) : 0.0;
    const double half = spread ? t * sd / std::sqrt(n) : 0.0;
    // one run has no spread: its sd and interval are not defined (null)
    j["metrics"][name] = {{"mean", mean},
                          {"std", spread ? Json(sd) : Json(nullptr)},
                          {"ci95", spread ? Json{mean - half, mean + half} : Json(nullptr)},
                          {"min", lo},
                          {"max", hi}};
  }
  return j;
}

const std::vector<std::string>& metric_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    const Json all = metrics_json(RunMetrics{});
    for (const auto& [k, v] : all.items()) n.push_back(k);
    return n;
  }();
  return names;
}

Json run_summary(const RunResult& r, const Json& inputs, std::uint64_t seed) {
  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "simulate";
  j["soil_model"] = r.soil_model;
  j["seed"] = seed;
  j["inputs"] = inputs;
  const Json metrics = metrics_json(r.metrics);
  for (const auto& [k, v] : metrics.items()) j[k] = v;
  j["events"] = r.events.size();
  j["solver"] = {{"steps", r.solver.steps},
                 {"rhs_evaluations", r.solver.rhs_evaluations},
                 {"root_evaluations", r.solver.root_evaluations},
                 {"jacobian_evaluations", r.solver.jacobian_evaluations},
                 {"error_test_failures", r.solver.error_test_failures}};
  return j;
}

void write_run_outputs(const fs::path& dir, const RunResult& r, const Json& inputs,
                       std::uint64_t seed, const Json& extra, TimeseriesStream* stream) {
  Json summary = run_summary(r, inputs, seed);
  for (const auto& [k, v] : extra.items()) summary[k] = v;
  // moved in, not copied (an initializer list's elements are const)
  std::vector<std::pair<std::string, std::string>> files;
  files.reserve(3);
  if (!stream) files.emplace_back("timeseries.csv", timeseries_csv(r, inputs, seed));
  files.emplace_back("events.csv", events_csv(r, inputs, seed));
  files.emplace_back("summary.json", summary.dump(2) + "\n");
  if (stream) {
    write_files_atomically(dir, files, field_data::Durability::power_loss, {&stream->file()});
  } else {
    write_files_atomically(dir, files);
  }
}

struct TimeseriesStream::State {
  static constexpr std::size_t kBlockRows = 2048;
  field_data::StreamedFile file;
  std::string head;
  std::size_t columns = timeseries_columns();
  std::vector<double> block;  ///< the producer's rows not yet handed over
  std::mutex mutex;
  std::condition_variable ready;
  std::deque<std::vector<double>> queue;  ///< full blocks, in order
  std::vector<std::vector<double>> spare;  ///< written blocks, for the producer to fill again
  bool done = false;                      ///< no more blocks (the run ended or failed)
  bool finished = false;
  std::atomic<bool> failed{false};  ///< the writer stopped; the producer drops its rows
  std::exception_ptr error;
  std::optional<BackgroundTask> writer;

  State(const fs::path& dir, const Json& inputs, std::uint64_t seed)
      : file(dir, "timeseries.csv"), head(timeseries_head(inputs, seed)) {
    block.reserve(kBlockRows * columns);
  }

  /// Queues the producer's block and takes a written one back, so that no block takes fresh
  /// memory: a block freed by one thread while the other runs costs both threads its pages again.
  void hand_over() {
    if (block.empty()) return;
    std::vector<double> next;
    {
      const std::lock_guard lock(mutex);
      queue.push_back(std::move(block));
      if (!spare.empty()) {
        next = std::move(spare.back());
        spare.pop_back();
      }
    }
    ready.notify_one();
    next.clear();
    next.reserve(kBlockRows * columns);
    block = std::move(next);
  }

  /// The writer: the head, then each block as it comes, until done.
  void write() {
    try {
      file.append(head);
      std::string text;
      for (;;) {
        std::vector<double> rows;
        {
          std::unique_lock lock(mutex);
          ready.wait(lock, [&] { return done || !queue.empty(); });
          if (queue.empty()) return;
          rows = std::move(queue.front());
          queue.pop_front();
        }
        text.clear();
        text.reserve(rows_capacity(rows.size() / columns));
        append_rows(text, rows.data(), rows.size() / columns);
        file.append(text);
        const std::lock_guard lock(mutex);
        spare.push_back(std::move(rows));
      }
    } catch (...) {
      error = std::current_exception();
      failed = true;
    }
  }

  /// Ends the writer once the blocks handed over are written (discard: at once, dropping them).
  void stop(bool discard) {
    {
      const std::lock_guard lock(mutex);
      if (discard) queue.clear();
      done = true;
    }
    ready.notify_one();
    if (writer) writer->wait();
  }
};

TimeseriesStream::TimeseriesStream(const fs::path& dir, const Json& inputs, std::uint64_t seed)
    : state_(std::make_unique<State>(dir, inputs, seed)) {
  State* st = state_.get();
  st->writer.emplace([st] { st->write(); });
}

TimeseriesStream::~TimeseriesStream() {
  if (state_->finished) return;
  try {
    state_->stop(true);  // the file's temporary goes with state_
  } catch (...) {  // write() catches its own; nothing else to report
  }
}

void TimeseriesStream::sample(const TimeSeries& series) {
  State& st = *state_;
  if (st.failed) return;
  const std::size_t at = st.block.size();
  st.block.resize(at + st.columns);
  row_values(series, series.size() - 1, st.block.data() + at);
  if (st.block.size() >= State::kBlockRows * st.columns) st.hand_over();
}

void TimeseriesStream::finish() {
  State& st = *state_;
  st.hand_over();
  st.stop(false);
  st.finished = true;
  if (st.error) std::rethrow_exception(st.error);
}

field_data::StreamedFile& TimeseriesStream::file() { return state_->file; }

}  // namespace ntsu::studies
