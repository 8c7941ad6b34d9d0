#pragma once
/// The one error hierarchy of ntsu. Every library throws one of these (or a class derived from
/// one), and the command line maps them to exit codes in one place (studies/cli/exit_codes.cpp):
///
///   InputError   2  bad input: an option, a card key, a table cell, a file that cannot be used
///   ComputeError 3  the computation failed: an integrator gave up, an external tool failed
///   OutputError  4  an output cannot be written: the directory is not writable, the disk is full
///
/// std::invalid_argument from a library counts as bad input too (2); anything else is an internal
/// error (1). Header-only: every library can use it without linking anything.

#include <stdexcept>
#include <string>

namespace ntsu {

enum class ExitCode : int {
  ok = 0,
  internal_error = 1,
  bad_input = 2,
  compute_failure = 3,
  output_failure = 4,
  interrupted = 130,  ///< stopped by SIGINT/SIGTERM with its state saved: rerun to resume
};

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
  [[nodiscard]] virtual ExitCode exit_code() const noexcept = 0;
};

class InputError : public Error {
 public:
  using Error::Error;
  [[nodiscard]] ExitCode exit_code() const noexcept override { return ExitCode::bad_input; }
};

class ComputeError : public Error {
 public:
  using Error::Error;
  [[nodiscard]] ExitCode exit_code() const noexcept override { return ExitCode::compute_failure; }
};

class OutputError : public Error {
 public:
  using Error::Error;
  [[nodiscard]] ExitCode exit_code() const noexcept override { return ExitCode::output_failure; }
};

}  // namespace ntsu
