#pragma once
/// The one job pool of ntsu (sweeps, fits, optimization grids), on oneTBB.
///
/// parallel_for runs fn(i) for every i in [0, n) on at most `jobs` threads. Each i writes only its
/// own results (by index), so the outcome does not depend on the thread count or the order the
/// jobs ran in. An exception thrown by fn is carried to the caller (oneTBB cancels the jobs not yet
/// started and rethrows the first exception in the calling thread): never std::terminate. Work
/// that must finish for every i (a sweep's runs) catches its own failures per i.

#include <cstddef>
#include <functional>

namespace ntsu::studies {

/// Threads for a job count option: 0 means every core this process may run on (its affinity
/// mask); otherwise `jobs` (>= 1), honoured even beyond the cores.
[[nodiscard]] int resolve_jobs(int jobs);

void parallel_for(std::size_t n, int jobs, const std::function<void(std::size_t)>& fn);

}  // namespace ntsu::studies
