#pragma once
/// The one channel table: every sampled quantity of a run, with its timeseries.csv column, its
/// unit, what it is, and where it comes from (an accessor on model::Observation). The time series,
/// the CSV header and values, and the plots all read this table; nothing else lists the channels.

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "ntsu/model/row_unit.hpp"

namespace ntsu::studies {

struct TimeSeries;

struct Channel {
  std::string_view column;       ///< timeseries.csv header, with its unit: "frame_y_mm"
  std::string_view unit;         ///< of the column: "mm"
  std::string_view description;  ///< for plot labels
  double scale;                  ///< column value = scale * SI value
  std::vector<double> TimeSeries::*series;        ///< where the run keeps it (SI)
  double (*observe)(const model::Observation& o);  ///< its SI value at a sample
};

/// Every channel but time, in timeseries.csv order (time_s is the first column).
[[nodiscard]] std::span<const Channel> channels();

/// The channel of a timeseries.csv column, or nullptr.
[[nodiscard]] const Channel* find_channel(std::string_view column);

/// The channel kept in a TimeSeries member (every member but time_s has one).
[[nodiscard]] const Channel& channel_of(std::vector<double> TimeSeries::*series);

/// "frame vertical position [mm]": an axis label.
[[nodiscard]] std::string axis_label(const Channel& c);

}  // namespace ntsu::studies
