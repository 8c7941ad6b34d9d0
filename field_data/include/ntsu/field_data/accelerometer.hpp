#pragma once
/// Field accelerometer records (`ntsu field`): a CSV (read with field_data::Table, '#' comment
/// lines allowed) with one column per channel and an optional time column. With a time column the
/// times must increase, each step within 10 % of the record's mean step (uniform sampling), and a
/// rate given beside it must agree within 1 %; without one, the rate must be given. Every error is
/// an InputError naming the file, the 1-based line and the column where one applies
/// ("rec.csv:51: column 'time_s': time 0.04 s does not follow 0.048 s (time must increase)").

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ntsu::field_data {

inline constexpr double kStandardGravity_m_per_s2 = 9.80665;

struct AccelerometerRecordSpec {
  std::string time_column = "time_s";  ///< used when present in the file
  std::vector<std::string> channels;   ///< default: every column but the time column
  double scale_to_m_per_s2 = 1.0;      ///< 1 for m/s2, kStandardGravity_m_per_s2 for g
  std::optional<double> rate_Hz;       ///< required without a time column
  std::size_t min_samples = 1;         ///< fewer rows are refused ("record too short")
};

struct AccelerometerRecord {
  std::vector<double> time_s;                              ///< from the column, or i / rate
  std::vector<std::string> channels;
  std::vector<std::vector<double>> acceleration_m_per_s2;  ///< [channel][sample]
  double rate_Hz = 0.0;
  std::string rate_source;  ///< "time column", "time column (agrees with the rate given)", "rate given"
};

[[nodiscard]] AccelerometerRecord load_accelerometer_record(const std::filesystem::path& file,
                                                            const AccelerometerRecordSpec& spec);
/// The same from the file's text; `source` names it in messages.
[[nodiscard]] AccelerometerRecord parse_accelerometer_record(std::string_view text, const std::string& source,
                                                             const AccelerometerRecordSpec& spec);

}  // namespace ntsu::field_data
