#pragma once
/// MPI-distributed studies (issue 13): the ranks of an `mpirun -n N ntsu doe|sensitivity ...` job.
///
/// Built with the CMake option NTSU_MPI (on when MPI is found); without it, and in a process not
/// started by mpirun, there is one rank (0 of 1) and nothing here calls MPI, so `ntsu simulate` and
/// every library user never initialize it. MPI is initialized on the first call of world() in a
/// process that mpirun started (OpenMPI's OMPI_COMM_WORLD_SIZE is set) and finalized at exit.
///
/// Rank 0 writes every file; the other ranks compute and send their results to it as text, so the
/// ranks need no shared disk. Only rank 0's main thread and each worker's main thread call MPI
/// (MPI_THREAD_FUNNELED); the computations run on each rank's job pool (jobs.hpp).
///
/// Test hooks (environment variables read for this purpose only, see tests/cli/mpi.sh):
///   NTSU_TEST_MPI_VERSION=TEXT   this rank claims ntsu version TEXT in the handshake
///   NTSU_TEST_MPI_FAIL_AFTER=N   this rank (a worker) fails as a rank after N computed tasks: its
///                                next task throws, as a rank whose host lost its disk would

#include <atomic>
#include <cstddef>
#include <exception>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ntsu/errors.hpp"

namespace ntsu::studies::mpi {

/// Whether this ntsu was built with MPI.
[[nodiscard]] bool built();
/// Whether mpirun started this process (with any rank count; false when MPI is not built).
[[nodiscard]] bool launched();
/// The rank count mpirun gave (1 when not launched); known without initializing MPI.
[[nodiscard]] int launched_size();

struct World {
  int rank = 0;
  int size = 1;
};
/// This process's rank and the rank count; initializes MPI on the first call when launched().
[[nodiscard]] World world();

/// An error found on another rank (or a disagreement that rank 0 reports): the process exits with
/// `code` without printing it, since rank 0 prints the one message for the whole job.
class PeerError : public Error {
 public:
  PeerError(const std::string& what, ExitCode code) : Error(what), code_(code) {}
  [[nodiscard]] ExitCode exit_code() const noexcept override { return code_; }

 private:
  ExitCode code_;
};

/// The start handshake, on every rank before anything is written: each rank gives the text of its
/// resolved inputs (hashed, SHA-256) and the error its own validation threw (null: none); every rank
/// compares the ntsu versions, the digests and the errors of all. When all agree and none failed it
/// returns; otherwise it throws on every rank: rank 0 its own error, or an InputError naming the
/// ranks that differ or failed (exit 2, the job writes nothing); the other ranks a PeerError.
/// One rank: rethrows `local_error` if any.
void handshake(const std::string& inputs_text, std::exception_ptr local_error);

/// The dynamic map over the ranks: rank 0 hands out task indices one at a time to whichever rank
/// asks (every rank keeps `jobs` threads busy and one task in reserve), and itself computes on its
/// own threads too. Every rank calls map() with the same `tasks` (only rank 0's are used).
struct MapHooks {
  /// The result of a task as text (any rank, on its threads); nullopt: not run (stopped), not
  /// accepted. On a worker, an exception is that rank's failure (rank_failed).
  std::function<std::optional<std::string>(std::size_t task)> compute;
  /// Rank 0: a task's result, from the rank that computed it; called concurrently for distinct
  /// tasks. An exception thrown here stops the map and is rethrown by map() on rank 0.
  std::function<void(std::size_t task, int rank, const std::string& result)> accept;
  /// Rank 0: a task whose compute threw on worker `rank`: that rank failed and takes no more work;
  /// the tasks it held but had not started go to the other ranks.
  std::function<void(std::size_t task, int rank, const std::string& error)> rank_failed;
  /// This rank's own stop request (signals, test hooks), polled between tasks.
  std::function<bool()> stop;
  /// Set by map() when any rank stopped: no more tasks are handed out on any rank, the tasks in
  /// progress finish and are accepted. Compute may poll it (a DEM run in progress stops on it).
  std::atomic<bool>* stopping = nullptr;
};

/// Runs the map. One rank: the tasks on the job pool, exceptions of compute carried to the caller
/// as parallel_for does. Rank 0 returns when every rank is done; an exception of rank 0's own
/// compute stops the map and is rethrown once the other ranks are done.
void map(const std::vector<std::size_t>& tasks, int jobs, const MapHooks& hooks);

}  // namespace ntsu::studies::mpi
