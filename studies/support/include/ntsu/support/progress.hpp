#pragma once
/// The one progress bar of ntsu (sweeps, cone tests, calibrations): one line on stderr,
///   "label [=============>                ]  43%  detail  1m05s left"
/// redrawn in place ('\r', the rest of the line cleared), at most about 10 times a second. The
/// time left is the elapsed time since construction scaled by (1 - fraction) / fraction (shown
/// once more than 1 % is done). It draws only when enabled and stderr is a terminal (or, for
/// tests, on a stream given to it). Thread-safe: any thread may call update().

#include <chrono>
#include <functional>
#include <iosfwd>
#include <mutex>
#include <string>

namespace ntsu::studies {

class ProgressBar {
 public:
  using Clock = std::chrono::steady_clock;
  using Now = std::function<Clock::time_point()>;

  /// Draws on stderr when `enabled` and stderr is a terminal; otherwise does nothing.
  ProgressBar(std::string label, bool enabled);
  /// Draws on `out` when `enabled` (no terminal check); `now` replaces the clock (tests).
  ProgressBar(std::string label, bool enabled, std::ostream& out, Now now = Clock::now);
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;
  /// Ends the line (finish()) if anything was drawn.
  ~ProgressBar();

  /// Whether the bar draws at all.
  [[nodiscard]] bool enabled() const { return out_ != nullptr; }

  /// Records the state (fraction clamped to [0, 1]); redraws unless the last redraw was less than
  /// 0.1 s ago.
  void update(double fraction, std::string detail = {});
  /// Draws the last state once more, without the time left, and ends the line; later calls do
  /// nothing.
  void finish();

  /// The line for a state (no '\r'): "label [==>  ]  43%  detail  1m05s left".
  [[nodiscard]] static std::string render(const std::string& label, double fraction, const std::string& detail,
                                          double elapsed_s, bool final);

 private:
  void draw(bool final);  // with mutex_ held

  std::string label_;
  std::ostream* out_ = nullptr;
  Now now_;
  Clock::time_point start_;
  Clock::time_point last_draw_{};
  bool drawn_ = false;
  bool finished_ = false;
  double fraction_ = 0.0;
  std::string detail_;
  std::mutex mutex_;
};

}  // namespace ntsu::studies
