#pragma once
/// Files a run leaves behind: timeseries.csv, events.csv, summary.json. Every file records the
/// ntsu version, the inputs and the seed. Files are written beside their final names and renamed
/// only when all are complete, so an interrupted or failed write leaves no partial output.

#include "ntsu/errors.hpp"
#include <filesystem>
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

/// Writes DIR/timeseries.csv, DIR/events.csv and DIR/summary.json (creating DIR).
/// `extra`: keys added to summary.json (a soil model's own, e.g. "dem").
void write_run_outputs(const std::filesystem::path& dir, const RunResult& r, const Json& inputs,
                       std::uint64_t seed, const Json& extra = Json::object());

}  // namespace ntsu::studies
