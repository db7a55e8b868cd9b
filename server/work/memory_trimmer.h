// MemoryTrimmer: gives the memory of closed sessions back to the operating system. glibc keeps
// what a program frees in its arenas for the next allocation, so a server whose sessions
// closed stayed at its peak RSS (64 robots' measurement sessions for a minute: 97 MB at start,
// 965 MB at the peak, still 964 MB after all of them closed). Told that a session closed, one
// background thread waits until no session has closed and no step has ended for `quiet` (a
// benchmark closing 64 sessions at its end trims once, not 64 times), then runs
// malloc_trim(0), which walks every arena and releases its free pages. Planning threads that
// allocate meanwhile wait for the arena being walked: measured 9 ms for a trim that released
// 10-20 MB while sessions ran, 158 ms for one that released 400 MB after the last close. And
// what it released comes back as page faults at the next step that needs it (8 us a page on
// the 2-core VM: a sensor frame's 4.6 MB message parsed into fresh pages took 9 ms more). So
// it runs once the server is idle, never between the steps of a busy one, and only once the
// server has shed sessions: with `open_sessions`, a trim is due when at most half of the
// sessions open at the busiest close since the last trim are still open (all of them closed,
// or 64 robots down to 30), not when a robot's episode ends and its next one takes the freed
// memory again (a robot searching episode after episode trimmed after each, and its next
// episode's first two frames then spent 10-20 ms more each in page faults).
//
// Thread-safety: all methods may be called from any thread. Without glibc it does nothing.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace ferret::server {

// This process's resident set in bytes (/proc/self/statm; 0 where there is none).
std::uint64_t ResidentBytes();

class MemoryTrimmer {
 public:
  // Without `open_sessions` every close is due a trim (after `quiet`); with it, a close that
  // leaves more than half of the sessions of the busiest close since the last trim open
  // (counted when the trim would run) is not. `open_sessions` is called on the trimmer's
  // thread and from SessionClosed.
  explicit MemoryTrimmer(std::chrono::milliseconds quiet = std::chrono::milliseconds(1000),
                         std::function<int()> open_sessions = nullptr);
  ~MemoryTrimmer();  // stops the thread without a last trim
  MemoryTrimmer(const MemoryTrimmer&) = delete;
  MemoryTrimmer& operator=(const MemoryTrimmer&) = delete;

  // A session closed (and is no longer counted by `open_sessions`): trim once none has and no
  // step has ended for `quiet`, if enough sessions are gone by then (constructor).
  void SessionClosed();
  // A step ended (the server is busy: a trim waits).
  void StepEnded();
  // Trims run so far, and trims that were due after a close but skipped because the closed
  // sessions' places were taken again.
  std::uint64_t trims() const;
  std::uint64_t skipped() const;

 private:
  void Loop() ABSL_LOCKS_EXCLUDED(mu_);
  bool StoppingOrPending() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return stopping_ || pending_;
  }

  const std::chrono::milliseconds quiet_;
  const std::function<int()> open_sessions_;
  mutable absl::Mutex mu_;
  bool pending_ ABSL_GUARDED_BY(mu_) = false;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::chrono::steady_clock::time_point last_close_ ABSL_GUARDED_BY(mu_);
  std::chrono::steady_clock::time_point last_step_ ABSL_GUARDED_BY(mu_);
  // Sessions open at the busiest close since the last trim (the close's own included).
  int peak_open_ ABSL_GUARDED_BY(mu_) = 0;
  std::uint64_t trims_ ABSL_GUARDED_BY(mu_) = 0;
  std::uint64_t skipped_ ABSL_GUARDED_BY(mu_) = 0;
  std::thread thread_;
};

}  // namespace ferret::server
