// Checkpointer: one background thread that stores the snapshots steps deferred (a step
// committed with a redo record returns its reply first). It takes them below the priority of
// the threads that answer robots and plan, and hands their store writes to a writer thread of
// its own at normal priority. Sessions are scheduled after each
// step and checkpointed `delay` later, so that a session whose next step has begun by then
// can decide to wait (ServerSession::Checkpoint); a checkpoint that gives way to a step is
// scheduled again by that step.
//
// Thread-safety: all methods may be called from any thread.
#pragma once

#include <chrono>
#include <deque>
#include <functional>
#include <memory>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "server/metrics/latency_recorder.h"
#include "server/work/store_writer.h"

namespace ferret::server {

class Checkpointable {
 public:
  virtual ~Checkpointable() = default;
  // See ServerSession::Checkpoint. `writes` (null: this thread) runs the store writes: the
  // background thread calls it below normal priority, and a write there would hold the store's
  // one writer while planning threads keep it off the core.
  virtual absl::StatusOr<bool> Checkpoint(bool may_yield, StoreWriter* writes) = 0;
};

class Checkpointer {
 public:
  // `metrics` (optional, borrowed) gets a "checkpoint" series (stored ones; failed ones as
  // errors) and a "checkpoint_deferred" one (those that gave way to a step: not errors, the
  // session is checkpointed later). `maintain` (optional) runs on the background thread after
  // each checkpoint it attempts (not after those Flush() runs, nor after those a Schedule()
  // after Flush() runs on its caller's thread): the store's housekeeping
  // (SessionStore::Maintain).
  explicit Checkpointer(LatencyRecorder* metrics = nullptr,
                        std::function<void()> maintain = nullptr,
                        std::chrono::milliseconds delay = std::chrono::milliseconds(0));
  ~Checkpointer();  // Flush()
  Checkpointer(const Checkpointer&) = delete;
  Checkpointer& operator=(const Checkpointer&) = delete;

  // Queues `target` (a session already queued is not queued twice). A target that is gone by
  // its turn is skipped. After Flush(), the checkpoint runs at once on the caller's thread.
  void Schedule(const std::shared_ptr<Checkpointable>& target);
  // Stops the thread and runs every queued checkpoint to the end (no yielding): on shutdown,
  // after the last step, so that a restart has nothing to re-execute.
  void Flush();

 private:
  void Loop() ABSL_LOCKS_EXCLUDED(mu_);
  void Run(const std::shared_ptr<Checkpointable>& target, bool may_yield) ABSL_LOCKS_EXCLUDED(mu_);
  bool StoppingOrQueued() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return stopping_ || !queue_.empty();
  }

  struct Entry {
    std::weak_ptr<Checkpointable> target;
    std::chrono::steady_clock::time_point due;
  };
  LatencyRecorder* const metrics_;
  const std::function<void()> maintain_;
  const std::chrono::milliseconds delay_;
  mutable absl::Mutex mu_;
  std::deque<Entry> queue_ ABSL_GUARDED_BY(mu_);  // in order of `due` (one delay for all)
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  StoreWriter writes_;  // the background checkpoints' store writes
  std::thread thread_;  // last: starts once the rest is built
};

}  // namespace ferret::server
