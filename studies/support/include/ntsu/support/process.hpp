#pragma once
/// Child processes of the studies (gnuplot for ntsu plot, mpirun for ntsu bench --studies): the one
/// way ntsu starts another program.

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace ntsu::studies {

/// Starts argv[0] (a path; with search_path, a name looked up in PATH) with argv, stdin from
/// /dev/null, stdout to `out` and stderr to `err` (empty: /dev/null; a file is created or
/// truncated). Returns its pid; throws std::system_error when it cannot be started.
[[nodiscard]] pid_t spawn_process(const std::vector<std::string>& argv, const std::filesystem::path& out,
                                  const std::filesystem::path& err, bool search_path = false);

/// Waits for a child: its exit status, 128 + the signal that ended it, or -1 when it cannot be waited for.
[[nodiscard]] int wait_process(pid_t pid);

}  // namespace ntsu::studies
