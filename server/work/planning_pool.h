// PlanningPool: the planning workers all sessions share (default one per core). Jobs run in
// arrival order; since a session has at most one step in flight, first-come-first-served is
// also fair between sessions: a step waits for at most the steps queued before it.
//
// Thread-safety: all methods may be called from any thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "absl/status/status.h"

namespace ferret::server {

class PlanningPool {
 public:
  // `workers` >= 1 threads; at most `max_queued` jobs wait (beyond: RESOURCE_EXHAUSTED).
  PlanningPool(int workers, int max_queued);
  ~PlanningPool();  // Shutdown(), then joins
  PlanningPool(const PlanningPool&) = delete;
  PlanningPool& operator=(const PlanningPool&) = delete;

  // Runs `job` on a worker and returns when it has run. While the job waits, `cancelled()`
  // is polled (every 10 ms): when it turns true the job is dropped and CANCELLED returned.
  // While it runs, `*cancel_flag` is set as soon as `cancelled()` turns true (the job's stop
  // condition reads it). `*queue_seconds` gets the time spent waiting for a worker.
  // RESOURCE_EXHAUSTED when the queue is full, UNAVAILABLE after Shutdown().
  absl::Status Run(std::function<void()> job, const std::function<bool()>& cancelled,
                   std::atomic<bool>* cancel_flag, double* queue_seconds);

  // New jobs are refused; queued and running jobs finish.
  void Shutdown();

  int workers() const { return static_cast<int>(threads_.size()); }
  int in_flight() const { return in_flight_.load(); }
  int queued() const;

 private:
  struct Job {
    std::function<void()> fn;
    bool started = false;
    bool finished = false;
    std::chrono::steady_clock::time_point enqueued;
    std::chrono::steady_clock::time_point started_at;
  };
  void WorkerLoop();

  const int max_queued_;
  mutable std::mutex mu_;
  std::condition_variable work_cv_;
  std::condition_variable done_cv_;
  std::deque<std::shared_ptr<Job>> queue_;
  bool shutdown_ = false;
  std::atomic<int> in_flight_{0};
  std::vector<std::thread> threads_;
};

}  // namespace ferret::server
