// EventFeed: the step and state events of one session that WatchSession streams, numbered from
// 1, the last kMaxEvents kept. A watcher that falls further behind skips the older ones.
//
// Thread-safety: all methods may be called concurrently.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "ferret/v1/service.pb.h"

namespace ferret::server {

class EventFeed {
 public:
  static constexpr std::size_t kMaxEvents = 256;

  void Publish(v1::SessionEvent event) ABSL_LOCKS_EXCLUDED(mu_);
  // Waits up to `timeout` for events numbered above `after` and appends them to `out` (when
  // not null); returns the number of the last event.
  std::uint64_t Wait(std::uint64_t after, std::chrono::milliseconds timeout,
                     std::vector<v1::SessionEvent>* out) const ABSL_LOCKS_EXCLUDED(mu_);
  // Drops all but the last `n` events (a closed session's feed: a watcher that comes later
  // starts from a snapshot of the session anyway) and holds those serialized (one allocation
  // each, not a message's many: a closed session stays in memory for a while). Numbering goes
  // on.
  void KeepLast(std::size_t n) ABSL_LOCKS_EXCLUDED(mu_);
  // Signals every waiter; each goes on waiting until an event or its timeout.
  void Wake() const;

 private:
  mutable absl::Mutex mu_;
  mutable absl::CondVar cv_;
  // The events kept, oldest first: those KeepLast left (serialized), then those published since.
  std::vector<std::string> kept_ ABSL_GUARDED_BY(mu_);
  std::deque<v1::SessionEvent> events_ ABSL_GUARDED_BY(mu_);
  std::uint64_t last_event_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace ferret::server
