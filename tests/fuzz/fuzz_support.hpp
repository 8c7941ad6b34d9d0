#pragma once
// Shared by the fuzz targets (tests/fuzz/fuzz_<name>.cpp): the outcome rule and a scratch directory.
//
// The rule: a loader given bad bytes throws ntsu::InputError (or a class derived from it) naming the
// file and saying what is wrong; that is an expected outcome. Anything else escaping (another
// exception, a crash, a sanitizer report, a hang) is a finding: it is reported on stderr and the
// process aborts, so that libFuzzer (or the replay driver, replay_main.cpp) records it.

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>
#include <string_view>
#include <system_error>
#include <typeinfo>

#include "ntsu/errors.hpp"

namespace ntsu::fuzz {

inline std::string_view text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// A finding: says what escaped and aborts.
[[noreturn]] inline void finding(const char* what, const char* detail) {
  std::fprintf(stderr, "ntsu fuzz finding: %s: %s\n", what, detail);
  std::fflush(stderr);
  std::abort();
}

/// The first line in which two texts differ, as "line N: 'a' / 'b'" (for a finding's message).
inline std::string first_difference(std::string_view a, std::string_view b) {
  std::size_t line = 1, start = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size() && a[i] == b[i]; ++i) {
    if (a[i] == '\n') {
      ++line;
      start = i + 1;
    }
  }
  const auto line_at = [start](std::string_view t) {
    const std::string_view rest = t.substr(std::min(start, t.size()));
    return std::string(rest.substr(0, rest.find('\n')));
  };
  return "line " + std::to_string(line) + ": '" + line_at(a) + "' / '" + line_at(b) + "'";
}

/// Whether two texts are the same but for numbers that differ by at most `rel` (relative): the
/// cards' writers scale values into the files' units (m to mm, Pa to MPa), which can move a value
/// read back by an ulp or two.
inline bool same_but_rounding(std::string_view a, std::string_view b, double rel = 1e-14) {
  const auto is_sep = [](char c) { return c == ' ' || c == ',' || c == '[' || c == ']' || c == '\n' || c == '='; };
  std::size_t i = 0, j = 0;
  while (i < a.size() || j < b.size()) {
    while (i < a.size() && is_sep(a[i])) ++i;
    while (j < b.size() && is_sep(b[j])) ++j;
    std::size_t ie = i, je = j;
    while (ie < a.size() && !is_sep(a[ie])) ++ie;
    while (je < b.size() && !is_sep(b[je])) ++je;
    const std::string ta(a.substr(i, ie - i)), tb(b.substr(j, je - j));
    if (ta != tb) {
      char *ea = nullptr, *eb = nullptr;
      const double x = std::strtod(ta.c_str(), &ea), y = std::strtod(tb.c_str(), &eb);
      if (ta.empty() || tb.empty() || *ea != '\0' || *eb != '\0') return false;
      if (!(std::abs(x - y) <= rel * std::max(std::abs(x), std::abs(y)))) return false;
    }
    i = ie;
    j = je;
  }
  return true;
}

/// f() for what ntsu itself wrote: a refusal is a finding too.
template <class F>
auto must_load(F&& f) {
  try {
    return f();
  } catch (const InputError& e) {
    finding("what ntsu wrote is refused on reading", e.what());
  }
}

/// Runs f(); an ntsu::InputError is the expected refusal of bad input; any other exception is a finding.
template <class F>
int guarded(F&& f) {
  try {
    f();
  } catch (const InputError&) {
    // the loader refused the input, naming the file: expected
  } catch (const std::exception& e) {
    finding(typeid(e).name(), e.what());
  } catch (...) {
    finding("unknown exception", "(not a std::exception)");
  }
  return 0;
}

/// A directory of this process for the targets whose loader reads a path: in /dev/shm when it is
/// writable (no disk traffic), else $TMPDIR or /tmp; removed at exit.
class Scratch {
 public:
  static const std::filesystem::path& dir() {
    static const Scratch s;
    return s.dir_;
  }
  /// Writes the bytes as dir()/name (replacing the file) and returns its path.
  static std::filesystem::path write(const std::string& name, std::string_view bytes) {
    std::filesystem::path file = dir() / name;
    const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (fd < 0) finding("scratch", ("cannot write " + file.string()).c_str());
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
      if (n <= 0) finding("scratch", ("cannot write " + file.string()).c_str());
      done += static_cast<std::size_t>(n);
    }
    ::close(fd);
    return file;
  }

  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;

 private:
  Scratch() {
    std::string base = "/dev/shm";
    if (::access(base.c_str(), W_OK) != 0) {
      const char* tmp = std::getenv("TMPDIR");
      base = tmp && *tmp ? tmp : "/tmp";
    }
    std::string pattern = base + "/ntsu-fuzz-XXXXXX";
    if (!::mkdtemp(pattern.data())) finding("scratch", ("cannot make a directory in " + base).c_str());
    dir_ = pattern;
  }
  ~Scratch() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::filesystem::path dir_;
};

}  // namespace ntsu::fuzz
