#include "ntsu/field_data/accelerometer.hpp"

#include <fmt/format.h>

#include <cmath>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/table.hpp"

namespace ntsu::field_data {

namespace {
constexpr double kRateTolerance = 0.01;     ///< a given rate against the time column
constexpr double kUniformTolerance = 0.10;  ///< each time step against the mean step

AccelerometerRecord record_from(const Table& t, const AccelerometerRecordSpec& spec) {
  const std::string& src = t.source();
  const bool has_time = t.has_column(spec.time_column);
  AccelerometerRecord r;
  r.channels = spec.channels;
  if (r.channels.empty()) {
    for (const auto& c : t.columns()) {
      if (c != spec.time_column) r.channels.push_back(c);
    }
    if (r.channels.empty()) throw InputError(src + ": no channel columns (columns: " + t.column_list() + ")");
  }
  for (const auto& c : r.channels) {
    if (!t.has_column(c)) throw InputError(src + ": no column '" + c + "' (columns: " + t.column_list() + ")");
    if (has_time && c == spec.time_column) {
      throw InputError(src + ": column '" + c + "' is the time column, not a channel");
    }
  }
  const std::size_t n = t.rows();
  if (n < spec.min_samples) {
    throw InputError(
        fmt::format("{}: record too short: {} samples (need at least {})", src, n, spec.min_samples));
  }
  for (const auto& c : r.channels) {
    std::vector<double> a = t.numeric(c);
    for (double& v : a) v *= spec.scale_to_m_per_s2;
    r.acceleration_m_per_s2.push_back(std::move(a));
  }

  if (!has_time) {
    if (!spec.rate_Hz) {
      throw InputError(src + ": no time column '" + spec.time_column +
                       "' and no sample rate given (columns: " + t.column_list() + ")");
    }
    r.rate_Hz = *spec.rate_Hz;
    r.rate_source = "rate given";
    r.time_s.resize(n);
    for (std::size_t i = 0; i < n; ++i) r.time_s[i] = static_cast<double>(i) / r.rate_Hz;
    return r;
  }
  r.time_s = t.numeric(spec.time_column);
  const auto& ts = r.time_s;
  for (std::size_t i = 1; i < n; ++i) {
    if (!(ts[i] > ts[i - 1])) {
      throw InputError(fmt::format("{}:{}: column '{}': time {} s does not follow {} s (time must increase)", src,
                                   t.line_of(i), spec.time_column, ts[i], ts[i - 1]));
    }
  }
  if (n < 2) throw InputError(fmt::format("{}: one sample: a time column needs at least two", src));
  const double dt = (ts.back() - ts.front()) / static_cast<double>(n - 1);
  for (std::size_t i = 1; i < n; ++i) {
    if (std::abs(ts[i] - ts[i - 1] - dt) > kUniformTolerance * dt) {
      throw InputError(fmt::format(
          "{}:{}: column '{}': step {} s from {} s, but the record's mean step is {} s (a record must be "
          "uniformly sampled)",
          src, t.line_of(i), spec.time_column, ts[i] - ts[i - 1], ts[i - 1], dt));
    }
  }
  r.rate_Hz = 1.0 / dt;
  r.rate_source = "time column";
  if (spec.rate_Hz) {
    if (std::abs(*spec.rate_Hz - r.rate_Hz) > kRateTolerance * r.rate_Hz) {
      throw InputError(
          fmt::format("{}: column '{}': the time column gives {:.6g} Hz, which contradicts the rate {:.6g} Hz", src,
                      spec.time_column, r.rate_Hz, *spec.rate_Hz));
    }
    r.rate_source = "time column (agrees with the rate given)";
  }
  return r;
}

}  // namespace

AccelerometerRecord load_accelerometer_record(const std::filesystem::path& file,
                                              const AccelerometerRecordSpec& spec) {
  return record_from(Table::read_csv(file), spec);
}

AccelerometerRecord parse_accelerometer_record(std::string_view text, const std::string& source,
                                               const AccelerometerRecordSpec& spec) {
  return record_from(Table::parse_csv(text, source), spec);
}

}  // namespace ntsu::field_data
