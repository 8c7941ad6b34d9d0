#pragma once
/// Files a run leaves behind: timeseries.csv, events.csv, summary.json. Every file records the
/// ntsu version, the inputs and the seed. Files are written beside their final names and renamed
/// only when all are complete, so an interrupted or failed write leaves no partial output.

#include "ntsu/errors.hpp"
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "ntsu/field_data/files.hpp"
#include "ntsu/run/run.hpp"

namespace ntsu::studies {

using Json = nlohmann::ordered_json;

using ntsu::OutputError;

[[nodiscard]] std::string ntsu_version();

/// Throws OutputError unless `dir` exists as a writable directory or can be created; creates
/// nothing.
void check_output_directory(const std::filesystem::path& dir);

/// The run settings as JSON (recorded in every output).
[[nodiscard]] Json settings_json(const RunSettings& settings);

/// The metrics as a flat JSON object with the names of MODEL.md section 6.
[[nodiscard]] Json metrics_json(const RunMetrics& m);

/// The metric names of metrics_json, in its order (the metric columns of every results table).
[[nodiscard]] const std::vector<std::string>& metric_names();

/// Per metric over replicated runs (the same settings on other seeds): mean, sample sd, the 95%
/// interval of the mean (Student t, R - 1 degrees of freedom), min and max; and "count". With a
/// single run, std and ci95 are null (not defined).
[[nodiscard]] Json replicate_statistics(const std::vector<RunMetrics>& runs);
/// The same over runs' metrics_json objects (e.g. read back from run records).
[[nodiscard]] Json replicate_statistics(const std::vector<Json>& metrics);

/// summary.json content: version, command, seed, inputs, metrics, solver statistics.
[[nodiscard]] Json run_summary(const RunResult& r, const Json& inputs, std::uint64_t seed);

/// The one atomic writer (field_data/files.hpp): every file beside its final name, fsync()ed, then
/// all renamed, so that a failure leaves no partial file. Throws OutputError.
using field_data::write_file_atomically;
using field_data::write_files_atomically;

class TimeseriesStream;

/// Writes DIR/timeseries.csv, DIR/events.csv and DIR/summary.json (creating DIR).
/// `extra`: keys added to summary.json (a soil model's own, e.g. "dem"). `stream`: timeseries.csv
/// as written during the run (below, finished), committed with the other two instead of being
/// formatted from r.series.
void write_run_outputs(const std::filesystem::path& dir, const RunResult& r, const Json& inputs,
                       std::uint64_t seed, const Json& extra = Json::object(),
                       TimeseriesStream* stream = nullptr);

/// timeseries.csv written while its run goes, byte for byte what write_run_outputs formats from
/// the finished series: sample() (the run's RunControl::after_sample) copies each new sample into a
/// block of rows, and a background task of the job pool formats each full block and appends it to
/// the file's temporary (field_data::StreamedFile), on the other core while the run integrates.
/// finish() hands over the last rows and waits for the task; write_run_outputs(..., this) then
/// commits the file with events.csv and summary.json. Destroyed unfinished (the run failed), it
/// stops the task and leaves nothing. Throws OutputError naming the file.
class TimeseriesStream {
 public:
  TimeseriesStream(const std::filesystem::path& dir, const Json& inputs, std::uint64_t seed);
  ~TimeseriesStream();
  TimeseriesStream(const TimeseriesStream&) = delete;
  TimeseriesStream& operator=(const TimeseriesStream&) = delete;

  void sample(const TimeSeries& series);
  void finish();
  [[nodiscard]] field_data::StreamedFile& file();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace ntsu::studies
