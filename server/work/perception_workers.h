// PerceptionWorkers: the threads every session's perception runs on (ServerOptions::
// perception_threads, default one per planning worker), in arrival order, each job on the
// idle thread of lowest index.
//
// Why threads of its own: a 640x480 frame's perception allocates its large short-lived buffers
// (clouds, voxel lists, images; tens of MB live at its peak, ~115 MB allocated per frame)
// through malloc. Run on whichever gRPC thread took the step, it raised the high-water mark of
// every malloc arena those threads share, and each arena keeps its mark resident: one sensor
// session at 1 s budgets peaked 10-35 MB higher than with a single arena. Its own threads keep
// one mark per thread used, and the lowest idle thread taking each job keeps a lone session's
// frames on one thread: the others are used only when frames arrive together. Perception also
// no longer runs on more threads at once than this, so that under load it leaves the planning
// workers their cores.
//
// Thread-safety: Run may be called from any thread, also while others run.
#pragma once

#include <chrono>
#include <deque>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"

namespace ferret::server {

class PerceptionWorkers {
 public:
  explicit PerceptionWorkers(int threads);  // at least 1 thread
  ~PerceptionWorkers();                     // runs what is queued, then joins
  PerceptionWorkers(const PerceptionWorkers&) = delete;
  PerceptionWorkers& operator=(const PerceptionWorkers&) = delete;

  // Runs `job` on a worker and returns when it has run; `*wait_seconds` (when not null) gets
  // the time it waited for one. INTERNAL when the job threw (a library's exception on a frame
  // it could not take; the worker carries on).
  absl::Status Run(const std::function<void()>& job, double* wait_seconds = nullptr)
      ABSL_LOCKS_EXCLUDED(mu_);

 private:
  struct Job {
    const std::function<void()>* fn = nullptr;
    std::chrono::steady_clock::time_point enqueued, started;
    bool finished = false;
    absl::Status status;
  };
  // What worker `index` waits for: a job it is the lowest idle worker for, or the end.
  struct Turn {
    const PerceptionWorkers* pool;
    int index;
    bool Ready() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(pool->mu_);
  };
  void Loop(int index);

  mutable absl::Mutex mu_;
  std::deque<std::shared_ptr<Job>> queue_ ABSL_GUARDED_BY(mu_);
  std::vector<char> busy_ ABSL_GUARDED_BY(mu_);  // per worker
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;
};

}  // namespace ferret::server
