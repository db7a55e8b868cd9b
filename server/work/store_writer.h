// StoreWriter: one background thread that runs store writes in the order they were posted.
// Steps hand it the writes that need not hold up their caller: the redo record a step stores
// while its search finishes (the reply waits for it, the search does not), on a second writer
// the complete step row written after the reply, on a third the frames of sensor steps; the
// Checkpointer its snapshots.
// SQLite serialises writers anyway; one thread per kind of write is enough. The thread keeps
// its creator's priority: a write holds the store's one writer, which step commits wait for,
// and must not be kept off the core by the planning threads meanwhile.
//
// Thread-safety: all methods may be called from any thread.
#pragma once

#include <chrono>
#include <deque>
#include <functional>
#include <future>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"

namespace ferret::server {

class StoreWriter {
 public:
  // Each write runs `delay` after it was posted at the earliest (the moment a reply leaves is
  // the busiest of a step: the next request, the robot's own work).
  explicit StoreWriter(std::chrono::milliseconds delay = std::chrono::milliseconds(0));
  ~StoreWriter();  // Flush()
  StoreWriter(const StoreWriter&) = delete;
  StoreWriter& operator=(const StoreWriter&) = delete;

  // Queues `write`; the future gets its status. After Flush(), `write` runs at once on the
  // caller's thread.
  std::future<absl::Status> Post(std::function<absl::Status()> write);
  // Runs every queued write to the end, without their delays, and stops the thread (shutdown,
  // before the store closes). Idempotent.
  void Flush();
  // Writes whose futures are not ready yet.
  std::size_t pending() const;

 private:
  void Loop() ABSL_LOCKS_EXCLUDED(mu_);
  bool StoppingOrQueued() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return stopping_ || !queue_.empty();
  }

  struct Entry {
    std::function<absl::Status()> write;
    std::promise<absl::Status> done;
    std::chrono::steady_clock::time_point due;
  };
  const std::chrono::milliseconds delay_;
  mutable absl::Mutex mu_;
  std::deque<Entry> queue_ ABSL_GUARDED_BY(mu_);  // in order of `due` (one delay for all)
  std::size_t running_ ABSL_GUARDED_BY(mu_) = 0;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;  // last: starts once the rest is built
};

}  // namespace ferret::server
