// RedoLog: the steps of one session committed with a redo record after its stored snapshot,
// with their planning seconds: what a restore would re-execute (redo_record.h), and so what
// decides whether the next step may be committed the same way (--redo-limit-seconds) and when
// a checkpoint is worth its store writes.
//
// Thread-safety: all methods may be called concurrently (a checkpoint reads it without the
// session's step lock).
#pragma once

#include <cstdint>
#include <deque>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace ferret::server {

class RedoLog {
 public:
  using Entry = std::pair<std::uint64_t, double>;  // (sequence, planning seconds)

  // Planning seconds a restore would re-execute now.
  double Seconds() const ABSL_LOCKS_EXCLUDED(mu_);
  bool empty() const ABSL_LOCKS_EXCLUDED(mu_);
  // Whether what is left to redo is below `fraction` of the last step's redo limit.
  bool Below(double fraction) const ABSL_LOCKS_EXCLUDED(mu_);

  // A step committed with its redo record (`limit`: that step's redo limit).
  void Append(std::uint64_t sequence, double seconds, double limit) ABSL_LOCKS_EXCLUDED(mu_);
  // A step committed with its snapshot: nothing is left to redo.
  void Clear(double limit) ABSL_LOCKS_EXCLUDED(mu_);
  // A snapshot of the session after step `sequence` was stored.
  void DropThrough(std::uint64_t sequence) ABSL_LOCKS_EXCLUDED(mu_);
  // What a restore re-executed.
  void Replace(std::deque<Entry> entries) ABSL_LOCKS_EXCLUDED(mu_);

 private:
  double SecondsLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  mutable absl::Mutex mu_;
  std::deque<Entry> entries_ ABSL_GUARDED_BY(mu_);
  double limit_seconds_ ABSL_GUARDED_BY(mu_) = 2.0;  // the last step's StepContext value
};

}  // namespace ferret::server
