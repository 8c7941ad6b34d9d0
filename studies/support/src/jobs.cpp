#include "ntsu/support/jobs.hpp"

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <optional>

namespace ntsu::studies {

int resolve_jobs(int jobs) {
  if (jobs > 0) return jobs;
  // the cores this process may run on (its affinity mask: taskset, a cgroup's CPU set, mpirun's
  // binding of a rank to its core), not every core of the machine
  return std::max(1, tbb::info::default_concurrency());
}

void parallel_for(std::size_t n, int jobs, const std::function<void(std::size_t)>& fn) {
  if (n == 0) return;
  const int threads = std::min<int>(resolve_jobs(jobs), static_cast<int>(std::min<std::size_t>(n, 1u << 20)));
  if (threads <= 1) {
    for (std::size_t i = 0; i < n; ++i) fn(i);
    return;
  }
  // More threads than the process's cores (an explicit --jobs): raise oneTBB's worker limit, which
  // would otherwise hold the arena to the cores (and say so on stderr)
  std::optional<tbb::global_control> more;
  if (threads > tbb::info::default_concurrency())
    more.emplace(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
  tbb::task_arena arena(threads);
  arena.execute([&] {
    // One index per task, taken in order: dynamic scheduling of runs of unequal cost.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t i = r.begin(); i != r.end(); ++i) fn(i);
                      },
                      tbb::simple_partitioner{});
  });
}

struct BackgroundTask::Group {
  tbb::task_group tasks;
  bool waited = false;
};

BackgroundTask::BackgroundTask(std::function<void()> fn) : group_(std::make_unique<Group>()) {
  group_->tasks.run(std::move(fn));
}

BackgroundTask::~BackgroundTask() {
  if (group_->waited) return;
  try {
    group_->tasks.wait();
  } catch (...) {  // the owner did not ask: nothing to report it to
  }
}

void BackgroundTask::wait() {
  group_->waited = true;
  group_->tasks.wait();
}

}  // namespace ntsu::studies
