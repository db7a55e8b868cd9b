// PerceptionWorkers: the threads every session's perception runs on (ServerOptions::
// perception_threads, default 1), in arrival order.
//
// Why threads of its own: a 640x480 frame's perception allocates its large short-lived buffers
// (clouds, voxel lists, images; tens of MB live at its peak, ~115 MB allocated per frame)
// through malloc. Run on whichever gRPC thread took the step, it raised the high-water mark of
// every malloc arena those threads share, and each arena keeps its mark resident: one sensor
// session at 1 s budgets peaked 25-35 MB higher than with a single arena. Its own threads keep
// one mark per thread. Perception also no longer runs on more threads at once than this, so
// that under load it does not take the cores from the planning workers.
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

  int threads() const { return static_cast<int>(threads_.size()); }

 private:
  struct Job {
    const std::function<void()>* fn = nullptr;
    std::chrono::steady_clock::time_point enqueued, started;
    bool finished = false;
    absl::Status status;
  };
  void Loop();
  bool WorkOrStop() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return !queue_.empty() || stopping_;
  }

  mutable absl::Mutex mu_;
  std::deque<std::shared_ptr<Job>> queue_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;
};

}  // namespace ferret::server
