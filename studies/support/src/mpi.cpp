// The MPI layer of the studies (mpi.hpp). Without NTSU_HAVE_MPI: one rank, no MPI.
#include "ntsu/support/mpi.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string_view>

#include "ntsu/support/jobs.hpp"

#ifdef NTSU_HAVE_MPI
#define OMPI_SKIP_MPICXX 1  // the C API only (no deprecated C++ bindings)
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <set>
#include <thread>

#include "ntsu/field_data/reference_data.hpp"
#endif

namespace ntsu::studies::mpi {
namespace {

/// The one-rank map: the job pool, as parallel_for (its exceptions carried to the caller).
void map_one_rank(const std::vector<std::size_t>& tasks, int jobs, const MapHooks& h) {
  parallel_for(tasks.size(), jobs, [&](std::size_t k) {
    if (h.stop && h.stop()) return;
    if (auto r = h.compute(tasks[k])) h.accept(tasks[k], 0, *r);
  });
}

}  // namespace

int launched_size() {
  if (!built()) return 1;
  const char* s = std::getenv("OMPI_COMM_WORLD_SIZE");
  return s ? std::max(1, std::atoi(s)) : 1;
}

bool launched() { return built() && std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr; }

#ifndef NTSU_HAVE_MPI

bool built() { return false; }
World world() { return {}; }
void handshake(const std::string& /*inputs_text*/, std::exception_ptr local_error) {
  if (local_error) std::rethrow_exception(local_error);
}
void map(const std::vector<std::size_t>& tasks, int jobs, const MapHooks& hooks) { map_one_rank(tasks, jobs, hooks); }

#else

bool built() { return true; }

namespace {

constexpr int kTag = 7013;  // every message of the map: [type byte][task, 8 bytes][payload]
enum Type : char { ready = 'R', result = 'T', task = 'K', none = 'N', stop_all = 'S', failed = 'F', done = 'D' };

struct Initialized {
  World w;
  Initialized() {
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &w.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &w.size);
    std::atexit([] {
      int fin = 0;
      MPI_Finalized(&fin);
      if (!fin) MPI_Finalize();
    });
  }
};

std::string message(Type t, std::uint64_t id, std::string_view payload = {}) {
  std::string m(1 + sizeof id, '\0');
  m[0] = t;
  std::memcpy(m.data() + 1, &id, sizeof id);
  m += payload;
  return m;
}

void send(int to, const std::string& m) {
  MPI_Send(m.data(), static_cast<int>(m.size()), MPI_CHAR, to, kTag, MPI_COMM_WORLD);
}

struct Received {
  int from = 0;
  Type type = none;
  std::uint64_t id = 0;
  std::string payload;
};

/// A message if one is waiting (never blocks: a blocking receive of OpenMPI spins a core that the
/// computations need); the caller sleeps briefly when there is none.
std::optional<Received> poll() {
  int flag = 0;
  MPI_Status st;
  MPI_Iprobe(MPI_ANY_SOURCE, kTag, MPI_COMM_WORLD, &flag, &st);
  if (!flag) return std::nullopt;
  int count = 0;
  MPI_Get_count(&st, MPI_CHAR, &count);
  std::string buf(static_cast<std::size_t>(count), '\0');
  MPI_Recv(buf.data(), count, MPI_CHAR, st.MPI_SOURCE, kTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  Received r;
  r.from = st.MPI_SOURCE;
  r.type = static_cast<Type>(buf.at(0));
  std::memcpy(&r.id, buf.data() + 1, sizeof r.id);
  r.payload = buf.substr(1 + sizeof r.id);
  return r;
}

void nap() { std::this_thread::sleep_for(std::chrono::microseconds(100)); }

/// The wait between a main thread's polls: short after a message, doubling while none comes, up
/// to 2 ms. Every wake-up takes a core from a computation, and between two processes (two ranks
/// on one host) the switch costs the computation its caches and TLB as well: at 10,000 wake-ups a
/// second per rank the runs of a 2-rank sweep ran 13 % slower than the same runs on two threads.
/// A worker keeps two tasks in reserve: a task's round trip can take two such naps (the worker's
/// main thread, then rank 0's), 4 ms, and a surrogate run takes 2-4 ms, so a reserve of one left
/// a thread waiting.
class Backoff {
 public:
  void reset() { wait_us_ = kShortest_us; }
  void nap() {
    std::this_thread::sleep_for(std::chrono::microseconds(wait_us_));
    wait_us_ = std::min(2 * wait_us_, kLongest_us);
  }

 private:
  static constexpr int kShortest_us = 50, kLongest_us = 2000;
  int wait_us_ = kShortest_us;
};

/// A worker's sends, without blocking: an MPI_Send of a message above the eager limit (a run's
/// record) waits until rank 0 posts its receive, and OpenMPI spins a core meanwhile, the core a
/// computation needs. An MPI_Isend completes while the worker polls and naps instead; its
/// messages still arrive in the order they were sent.
class Outbox {
 public:
  Outbox() = default;
  Outbox(const Outbox&) = delete;
  Outbox& operator=(const Outbox&) = delete;
  ~Outbox() { flush(); }

  void send(int to, std::string m) {
    Pending& p = pending_.emplace_back();  // a deque: the buffer stays put until the send completes
    p.buffer = std::move(m);
    MPI_Isend(p.buffer.data(), static_cast<int>(p.buffer.size()), MPI_CHAR, to, kTag, MPI_COMM_WORLD, &p.request);
    (void)progress();
  }
  /// Frees the completed sends; true when none is pending.
  bool progress() {
    while (!pending_.empty()) {
      int flag = 0;
      MPI_Test(&pending_.front().request, &flag, MPI_STATUS_IGNORE);
      if (!flag) return false;
      pending_.pop_front();
    }
    return true;
  }
  /// Waits (napping) until every send has completed.
  void flush() {
    while (!progress()) nap();
  }

 private:
  struct Pending {
    std::string buffer;
    MPI_Request request = MPI_REQUEST_NULL;
  };
  std::deque<Pending> pending_;
};

/// Every rank's text, gathered on every rank.
std::vector<std::string> all_gather(const std::string& mine, int size) {
  int n = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(size)), offsets(static_cast<std::size_t>(size));
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  int total = 0;
  for (int r = 0; r < size; ++r) {
    offsets[static_cast<std::size_t>(r)] = total;
    total += counts[static_cast<std::size_t>(r)];
  }
  std::string all(static_cast<std::size_t>(total), '\0');
  MPI_Allgatherv(mine.data(), n, MPI_CHAR, all.data(), counts.data(), offsets.data(), MPI_CHAR, MPI_COMM_WORLD);
  std::vector<std::string> out;
  for (int r = 0; r < size; ++r)
    out.push_back(all.substr(static_cast<std::size_t>(offsets[static_cast<std::size_t>(r)]),
                             static_cast<std::size_t>(counts[static_cast<std::size_t>(r)])));
  return out;
}

/// A queue of task indices shared by a rank's threads.
class TaskQueue {
 public:
  void push_back(std::size_t t) {
    {
      std::lock_guard<std::mutex> l(m_);
      q_.push_back(t);
    }
    cv_.notify_one();
  }
  void push_front(const std::vector<std::size_t>& ts) {
    {
      std::lock_guard<std::mutex> l(m_);
      for (auto it = ts.rbegin(); it != ts.rend(); ++it) q_.push_front(*it);
    }
    cv_.notify_all();
  }
  std::optional<std::size_t> try_pop() {
    std::lock_guard<std::mutex> l(m_);
    return pop_locked();
  }
  /// Waits for a task, or returns nullopt once closed (the tasks left stay queued).
  std::optional<std::size_t> pop_wait() {
    std::unique_lock<std::mutex> l(m_);
    cv_.wait(l, [&] { return closed_ || !q_.empty(); });
    if (closed_) return std::nullopt;
    return pop_locked();
  }
  std::vector<std::size_t> drain() {
    std::lock_guard<std::mutex> l(m_);
    std::vector<std::size_t> v(q_.begin(), q_.end());
    q_.clear();
    return v;
  }
  bool empty() {
    std::lock_guard<std::mutex> l(m_);
    return q_.empty();
  }
  void close() {
    {
      std::lock_guard<std::mutex> l(m_);
      closed_ = true;
    }
    cv_.notify_all();
  }

 private:
  std::optional<std::size_t> pop_locked() {
    if (q_.empty()) return std::nullopt;
    const std::size_t t = q_.front();
    q_.pop_front();
    return t;
  }
  std::mutex m_;
  std::condition_variable cv_;
  std::deque<std::size_t> q_;
  bool closed_ = false;
};

std::size_t fail_after() {
  const char* s = std::getenv("NTSU_TEST_MPI_FAIL_AFTER");
  return s ? static_cast<std::size_t>(std::strtoull(s, nullptr, 10)) : SIZE_MAX;
}

void map_rank0(const std::vector<std::size_t>& tasks, int jobs, const MapHooks& h, int size) {
  TaskQueue queue;
  for (std::size_t t : tasks) queue.push_back(t);
  std::atomic<bool> local_stop{false}, local_done{false};
  std::exception_ptr local_error;
  std::mutex error_mutex;

  // rank 0's own share, on its job pool: it waits for work until the map is over (a failed
  // worker's tasks may come back)
  std::thread runner([&] {
    try {
      const int threads = std::max(1, resolve_jobs(jobs));
      parallel_for(static_cast<std::size_t>(threads), threads, [&](std::size_t) {
        while (auto t = queue.pop_wait()) {
          if (local_stop.load()) break;
          try {
            if (auto r = h.compute(*t)) h.accept(*t, 0, *r);
          } catch (...) {
            std::lock_guard<std::mutex> l(error_mutex);
            if (!local_error) local_error = std::current_exception();
            local_stop.store(true);
          }
        }
      });
    } catch (...) {
      std::lock_guard<std::mutex> l(error_mutex);
      if (!local_error) local_error = std::current_exception();
      local_stop.store(true);
    }
    local_done.store(true);
  });

  std::vector<std::set<std::size_t>> held(static_cast<std::size_t>(size));  // tasks handed out, by rank
  std::vector<char> worker_done(static_cast<std::size_t>(size), 0), worker_failed(static_cast<std::size_t>(size), 0);
  worker_done[0] = 1;
  bool stop_sent = false, closed = false;
  auto all_done = [&] {
    for (char d : worker_done)
      if (!d) return false;
    return true;
  };
  auto remote_held = [&] {
    for (const auto& s : held)
      if (!s.empty()) return true;
    return false;
  };
  auto reply = [&](int w) {
    std::optional<std::size_t> t;
    if (!stop_sent && !worker_failed[static_cast<std::size_t>(w)]) t = queue.try_pop();
    if (t) {
      held[static_cast<std::size_t>(w)].insert(*t);
      send(w, message(task, *t));
    } else {
      send(w, message(none, 0));
    }
  };
  Backoff idle;
  for (;;) {
    const bool stopping = local_stop.load() || (h.stop && h.stop()) || (h.stopping && h.stopping->load());
    if (stopping && !stop_sent) {
      stop_sent = true;
      if (h.stopping) h.stopping->store(true);
      local_stop.store(true);
      for (int w = 1; w < size; ++w)
        if (!worker_done[static_cast<std::size_t>(w)]) send(w, message(stop_all, 0));
    }
    if (!closed && (stop_sent || (queue.empty() && !remote_held()))) {
      closed = true;
      queue.close();
    }
    if (closed && local_done.load() && all_done()) break;
    auto m = poll();
    if (!m) {
      idle.nap();
      continue;
    }
    idle.reset();
    const auto w = static_cast<std::size_t>(m->from);
    switch (m->type) {
      case ready: reply(m->from); break;
      case result:
        held[w].erase(m->id);
        try {
          h.accept(m->id, m->from, m->payload);
        } catch (...) {
          std::lock_guard<std::mutex> l(error_mutex);
          if (!local_error) local_error = std::current_exception();
          local_stop.store(true);
        }
        break;
      case failed: {
        // payload: the error, '\0', then the tasks the rank held unstarted (8 bytes each)
        const std::size_t cut = m->payload.find('\0');
        const std::string error = m->payload.substr(0, cut);
        std::vector<std::size_t> back;
        if (cut != std::string::npos) {
          for (std::size_t p = cut + 1; p + 8 <= m->payload.size(); p += 8) {
            std::uint64_t id = 0;
            std::memcpy(&id, m->payload.data() + p, 8);
            back.push_back(id);
            held[w].erase(id);
          }
        }
        held[w].erase(m->id);
        worker_failed[w] = 1;
        try {
          h.rank_failed(m->id, m->from, error);
        } catch (...) {
          std::lock_guard<std::mutex> l(error_mutex);
          if (!local_error) local_error = std::current_exception();
          local_stop.store(true);
        }
        if (!closed) queue.push_front(back);
        break;
      }
      case stop_all:
        local_stop.store(true);
        break;
      case done:
        worker_done[w] = 1;
        // what it held unstarted when stopping stays not run; otherwise (never expected) it goes back
        if (!held[w].empty() && !stop_sent && !closed)
          queue.push_front(std::vector<std::size_t>(held[w].begin(), held[w].end()));
        held[w].clear();
        break;
      default: break;
    }
  }
  runner.join();
  if (local_error) std::rethrow_exception(local_error);
}

void map_worker(int jobs, const MapHooks& h, int rank) {
  const int threads = std::max(1, resolve_jobs(jobs));
  TaskQueue queue;
  std::mutex out_mutex;
  std::deque<std::string> outbox;  // messages for rank 0, sent by the main thread
  std::atomic<bool> stop{false}, failing{false};
  std::atomic<std::size_t> running{0}, computed{0};
  const std::size_t limit = fail_after();
  std::thread runner([&] {
    try {
      parallel_for(static_cast<std::size_t>(threads), threads, [&](std::size_t) {
        while (auto t = queue.pop_wait()) {
          if (stop.load() || failing.load()) {
            queue.push_front({*t});
            break;
          }
          ++running;
          std::string m;
          try {
            if (computed.fetch_add(1) >= limit)
              throw OutputError(fmt::format("rank {} failed (the test hook NTSU_TEST_MPI_FAIL_AFTER)", rank));
            const auto r = h.compute(*t);
            if (r) m = message(result, *t, *r);
          } catch (const std::exception& e) {
            failing.store(true);
            m = message(failed, *t, fmt::format("rank {}: {}", rank, e.what()));
          } catch (...) {
            failing.store(true);
            m = message(failed, *t, fmt::format("rank {}: unknown error", rank));
          }
          if (!m.empty()) {
            std::lock_guard<std::mutex> l(out_mutex);
            outbox.push_back(std::move(m));
          }
          --running;
        }
      });
    } catch (...) {
      failing.store(true);
    }
  });

  Outbox to_rank0;
  int requests = threads + 2;  // every thread busy and two tasks in reserve (Backoff)
  for (int i = 0; i < requests; ++i) to_rank0.send(0, message(ready, 0));
  bool told_stop = false, told_failed = false;
  Backoff idle;
  for (;;) {
    const bool own_stop = h.stop && h.stop();
    if (own_stop && !told_stop) {
      told_stop = true;
      stop.store(true);
      if (h.stopping) h.stopping->store(true);
      to_rank0.send(0, message(stop_all, 0));
    }
    std::deque<std::string> out;
    {
      std::lock_guard<std::mutex> l(out_mutex);
      out.swap(outbox);
    }
    for (std::string& m : out) {
      if (m[0] == failed) {
        // the tasks this rank holds unstarted go back to rank 0 with the first failure
        m += '\0';
        if (!told_failed) {
          told_failed = true;
          for (std::uint64_t t : queue.drain()) m.append(reinterpret_cast<const char*>(&t), sizeof t);
        }
      }
      const bool was_result = m[0] == result;
      to_rank0.send(0, std::move(m));
      if (was_result && !stop.load() && !failing.load()) {
        to_rank0.send(0, message(ready, 0));
        ++requests;
      }
    }
    if (!out.empty()) {
      idle.reset();
      continue;
    }
    (void)to_rank0.progress();
    if (requests == 0 && running.load() == 0 && (queue.empty() || stop.load() || failing.load())) break;
    auto m = poll();
    if (!m) {
      idle.nap();
      continue;
    }
    idle.reset();
    switch (m->type) {
      case task:
        --requests;
        if (stop.load() || failing.load()) break;  // not started: rank 0 keeps it as not run / gives it on
        queue.push_back(m->id);
        break;
      case none: --requests; break;
      case stop_all:
        stop.store(true);
        if (h.stopping) h.stopping->store(true);
        break;
      default: break;
    }
  }
  queue.close();
  runner.join();
  {
    // results finished after the last look
    std::lock_guard<std::mutex> l(out_mutex);
    for (std::string& m : outbox) to_rank0.send(0, std::move(m));
  }
  to_rank0.send(0, message(done, 0));
  to_rank0.flush();
}

}  // namespace

World world() {
  if (!launched()) return {};
  static const Initialized init;  // thread-safe, once
  return init.w;
}

void handshake(const std::string& inputs_text, std::exception_ptr local_error) {
  const World w = world();
  if (w.size == 1) {
    if (local_error) std::rethrow_exception(local_error);
    return;
  }
  std::string version = NTSU_VERSION;
  if (const char* v = std::getenv("NTSU_TEST_MPI_VERSION")) version = v;
  std::string error;
  ExitCode code = ExitCode::ok;
  if (local_error) {
    try {
      std::rethrow_exception(local_error);
    } catch (const Error& e) {
      error = e.what();
      code = e.exit_code();
    } catch (const std::invalid_argument& e) {
      error = e.what();
      code = ExitCode::bad_input;
    } catch (const std::exception& e) {
      error = e.what();
      code = ExitCode::internal_error;
    }
  }
  const std::string digest = field_data::sha256_hex(inputs_text);
  const auto versions = all_gather(version, w.size);
  const auto digests = all_gather(local_error ? std::string() : digest, w.size);
  const auto errors = all_gather(error, w.size);
  std::string problems;
  for (int r = 0; r < w.size; ++r) {
    const auto i = static_cast<std::size_t>(r);
    if (!errors[i].empty() && r != 0) problems += fmt::format("\n  rank {}: {}", r, errors[i]);
  }
  for (int r = 1; r < w.size; ++r) {
    const auto i = static_cast<std::size_t>(r);
    if (versions[i] != versions[0])
      problems += fmt::format("\n  rank {} runs ntsu {}, rank 0 ntsu {}", r, versions[i], versions[0]);
    else if (errors[i].empty() && errors[0].empty() && digests[i] != digests[0])
      problems += fmt::format("\n  rank {}'s inputs differ from rank 0's (SHA-256 {:.12} vs {:.12}): every rank needs "
                              "the same command line and the same cards and files at the same paths",
                              r, digests[i], digests[0]);
  }
  if (problems.empty() && !local_error) return;
  if (w.rank != 0) {
    throw PeerError(error.empty() ? "the handshake failed" : error, code == ExitCode::ok ? ExitCode::bad_input : code);
  }
  if (local_error && problems.empty()) std::rethrow_exception(local_error);
  const std::string head = fmt::format("mpirun: the {} ranks disagree; nothing was written:", w.size);
  if (!errors[0].empty()) problems = fmt::format("\n  rank 0: {}", errors[0]) + problems;
  throw InputError(head + problems);
}

void map(const std::vector<std::size_t>& tasks, int jobs, const MapHooks& hooks) {
  const World w = world();
  if (w.size == 1) return map_one_rank(tasks, jobs, hooks);
  if (w.rank == 0) return map_rank0(tasks, jobs, hooks, w.size);
  map_worker(jobs, hooks, w.rank);
}

#endif

}  // namespace ntsu::studies::mpi
