// PlanningPool: the planning slots all sessions share (default one per core). At most
// `workers` jobs run at once. Its worker threads may run below the process's other threads
// (`nice`); then every job runs on one. At normal priority a job that finds a slot free and
// nobody waiting runs on the calling thread itself (no hand-off, so no thread wake-up before
// or after it); otherwise it waits in arrival order for a worker thread. Since a session has at
// most one step in flight, first-come-first-served is also fair between sessions: a step waits for
// at most the steps queued before it.
//
// Thread-safety: all methods may be called from any thread. `cancelled` callbacks are called
// from other threads than the caller's (an idle worker polls those of jobs running inline).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"

namespace ferret::server {

class PlanningPool {
 public:
  // `workers` >= 1 slots and threads; at most `max_queued` jobs wait (beyond:
  // RESOURCE_EXHAUSTED). `nice` > 0: the workers run that much above the creating thread's
  // Linux nice value, at most 19 (a thread cannot raise its priority again, so no job then runs
  // on its caller's thread).
  PlanningPool(int workers, int max_queued, int nice = 0);
  ~PlanningPool();  // Shutdown(), then joins
  PlanningPool(const PlanningPool&) = delete;
  PlanningPool& operator=(const PlanningPool&) = delete;

  // Runs `job` (on this thread when a slot is free, no job waits and the workers are not
  // niced, else on a worker) and returns when it has run. While the job waits, `cancelled()` is
  // polled (every 10 ms): when it turns true the job is dropped and CANCELLED returned. While it
  // runs, `*cancel_flag` is set within about 10 ms of `cancelled()` turning true (the job's stop
  // condition reads it).
  // `*queue_seconds` gets the time spent waiting for a slot (0 when it ran at once).
  // RESOURCE_EXHAUSTED when the queue is full, UNAVAILABLE after Shutdown(), INTERNAL when the
  // job threw (the pool and its worker carry on).
  absl::Status Run(std::function<void()> job, const std::function<bool()>& cancelled,
                   std::atomic<bool>* cancel_flag, double* queue_seconds) ABSL_LOCKS_EXCLUDED(mu_);

  // New jobs are refused; queued and running jobs finish.
  void Shutdown();

  int workers() const { return static_cast<int>(threads_.size()); }
  int in_flight() const { return in_flight_.load(); }
  int queued() const ABSL_LOCKS_EXCLUDED(mu_);

 private:
  // Fields guarded by mu_ (the pool's), but for fn, which only the thread running it touches.
  struct Job {
    std::function<void()> fn;
    bool started = false;
    bool finished = false;
    absl::Status status;  // INTERNAL when the job threw
    std::chrono::steady_clock::time_point enqueued;
    std::chrono::steady_clock::time_point started_at;
  };
  // A job running on its caller's thread, whose cancellation an idle worker watches.
  struct Watched {
    const std::function<bool()>* cancelled;
    std::atomic<bool>* cancel_flag;
  };
  void WorkerLoop() ABSL_LOCKS_EXCLUDED(mu_);
  void PollWatchedLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const int slots_;
  const int max_queued_;
  const int nice_;
  mutable absl::Mutex mu_;
  absl::CondVar work_cv_;
  absl::CondVar done_cv_;
  std::deque<std::shared_ptr<Job>> queue_ ABSL_GUARDED_BY(mu_);
  std::vector<Watched*> watched_ ABSL_GUARDED_BY(mu_);
  std::chrono::steady_clock::time_point last_poll_ ABSL_GUARDED_BY(mu_);
  int running_ ABSL_GUARDED_BY(mu_) = 0;  // jobs holding a slot (worker or inline)
  bool shutdown_ ABSL_GUARDED_BY(mu_) = false;
  std::atomic<int> in_flight_{0};
  std::vector<std::thread> threads_;
};

}  // namespace ferret::server
