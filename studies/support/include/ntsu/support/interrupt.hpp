#pragma once
/// Safe interruption of long work (sweeps, DEM runs): SIGINT and SIGTERM only request a stop, which
/// the work polls at points where it can save its state.

#include <csignal>

namespace ntsu::studies {

/// Installs SIGINT/SIGTERM handlers that request a stop and restores the previous ones on exit.
/// SA_RESETHAND: a second signal takes the previous (default) action at once.
class SignalGuard {
 public:
  explicit SignalGuard(bool enabled);
  ~SignalGuard();
  SignalGuard(const SignalGuard&) = delete;
  SignalGuard& operator=(const SignalGuard&) = delete;
  /// A stop was requested since the guard was armed.
  [[nodiscard]] bool triggered() const;

 private:
  bool enabled_;
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

}  // namespace ntsu::studies
