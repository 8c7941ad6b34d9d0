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
#include <memory>

namespace ntsu::studies {

/// Threads for a job count option: 0 means every core this process may run on (its affinity
/// mask); otherwise `jobs` (>= 1), honoured even beyond the cores.
[[nodiscard]] int resolve_jobs(int jobs);

void parallel_for(std::size_t n, int jobs, const std::function<void(std::size_t)>& fn);

/// fn run on the job pool beside the caller, for work that overlaps the caller's own (a run's time
/// series formatted and written while the run goes). wait() returns when fn has returned (running
/// fn in the calling thread if no thread of the pool has taken it, so it ends on one core too) and
/// rethrows what fn threw; the destructor waits and discards it.
class BackgroundTask {
 public:
  explicit BackgroundTask(std::function<void()> fn);
  ~BackgroundTask();
  BackgroundTask(const BackgroundTask&) = delete;
  BackgroundTask& operator=(const BackgroundTask&) = delete;
  void wait();

 private:
  struct Group;
  std::unique_ptr<Group> group_;
};

}  // namespace ntsu::studies
