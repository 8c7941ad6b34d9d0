#include "ntsu/support/interrupt.hpp"

#include <atomic>

namespace ntsu::studies {
namespace {

// The one piece of process-wide mutable state: a signal handler can only reach a global. It is
// armed and cleared by SignalGuard (never otherwise) and only ever set to true by the handler;
// lock-free, so setting it is async-signal-safe.
std::atomic<bool> g_stop_signal{false};
static_assert(std::atomic<bool>::is_always_lock_free);

void on_stop_signal(int /*signal*/) { g_stop_signal.store(true); }

}  // namespace

SignalGuard::SignalGuard(bool enabled) : enabled_(enabled) {
  if (!enabled_) return;
  g_stop_signal.store(false);
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;
  ::sigaction(SIGINT, &sa, &old_int_);
  ::sigaction(SIGTERM, &sa, &old_term_);
}

SignalGuard::~SignalGuard() {
  if (!enabled_) return;
  ::sigaction(SIGINT, &old_int_, nullptr);
  ::sigaction(SIGTERM, &old_term_, nullptr);
  g_stop_signal.store(false);
}

bool SignalGuard::triggered() const { return enabled_ && g_stop_signal.load(); }

}  // namespace ntsu::studies
