#include "ntsu/support/progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <utility>

namespace ntsu::studies {

namespace {
constexpr int kWidth = 30;
constexpr double kRedrawInterval_s = 0.1;

std::string time_left(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  char buf[64];
  if (s >= 3600) {
    std::snprintf(buf, sizeof buf, "%ldh%02ldm left", s / 3600, s % 3600 / 60);
  } else {
    std::snprintf(buf, sizeof buf, "%ldm%02lds left", s / 60, s % 60);
  }
  return buf;
}
}  // namespace

ProgressBar::ProgressBar(std::string label, bool enabled)
    : ProgressBar(std::move(label), enabled && ::isatty(STDERR_FILENO) == 1, std::cerr) {}

ProgressBar::ProgressBar(std::string label, bool enabled, std::ostream& out, Now now)
    : label_(std::move(label)), out_(enabled ? &out : nullptr), now_(std::move(now)), start_(now_()) {}

ProgressBar::~ProgressBar() {
  try {
    finish();
  } catch (...) {  // a destructor must not throw; the bar is cosmetic
  }
}

std::string ProgressBar::render(const std::string& label, double fraction, const std::string& detail,
                                double elapsed_s, bool final) {
  if (!(fraction >= 0.0)) fraction = 0.0;  // NaN too
  fraction = std::min(fraction, 1.0);
  const int filled = static_cast<int>(fraction * kWidth);
  std::string bar(static_cast<std::size_t>(filled), '=');
  if (filled < kWidth) bar += '>';
  bar.resize(kWidth, ' ');
  std::string line = label.empty() ? "" : label + " ";
  char pct[16];
  std::snprintf(pct, sizeof pct, "%3d%%", static_cast<int>(100.0 * fraction));
  line += "[" + bar + "] " + pct;
  if (!detail.empty()) line += "  " + detail;
  if (!final && fraction > 0.01 && fraction < 1.0 && elapsed_s > 0.0) {
    line += "  " + time_left(elapsed_s * (1.0 - fraction) / fraction);
  }
  return line;
}

void ProgressBar::update(double fraction, std::string detail) {
  if (!out_) return;
  const std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  fraction_ = fraction;
  detail_ = std::move(detail);
  const auto t = now_();
  if (drawn_ && std::chrono::duration<double>(t - last_draw_).count() < kRedrawInterval_s) return;
  last_draw_ = t;
  draw(false);
}

void ProgressBar::finish() {
  if (!out_) return;
  const std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (!drawn_) return;
  draw(true);
  *out_ << '\n' << std::flush;
}

void ProgressBar::draw(bool final) {
  const double elapsed = std::chrono::duration<double>(now_() - start_).count();
  *out_ << '\r' << render(label_, fraction_, detail_, elapsed, final) << "\033[K" << std::flush;
  drawn_ = true;
}

}  // namespace ntsu::studies
