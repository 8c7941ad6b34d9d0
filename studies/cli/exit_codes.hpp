#pragma once
/// The one place where errors become exit codes and messages (ntsu/errors.hpp lists the codes).

#include <functional>

namespace ntsu::cli {

/// Runs a command; every exception it lets through is printed to stderr as "ntsu: error: ..."
/// (or "ntsu: solver failure: ...", "ntsu: internal error: ...") and mapped to its exit code.
/// Nothing escapes: no std::terminate.
[[nodiscard]] int run_guarded(const std::function<int()>& command) noexcept;

}  // namespace ntsu::cli
