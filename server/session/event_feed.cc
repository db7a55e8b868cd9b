#include "server/session/event_feed.h"

#include <algorithm>
#include <utility>

#include "absl/time/time.h"

namespace ferret::server {

void EventFeed::Publish(v1::SessionEvent event) {
  absl::MutexLock lock(&mu_);
  events_.push_back(std::move(event));
  ++last_event_;
  if (kept_.size() + events_.size() > kMaxEvents) {
    if (kept_.empty()) {
      events_.pop_front();
    } else {
      kept_.erase(kept_.begin());
    }
  }
  cv_.SignalAll();
}

std::uint64_t EventFeed::Wait(std::uint64_t after, std::chrono::milliseconds timeout,
                              std::vector<v1::SessionEvent>* out) const {
  absl::MutexLock lock(&mu_);
  const absl::Time deadline = absl::Now() + absl::FromChrono(timeout);
  while (last_event_ <= after) {
    if (cv_.WaitWithDeadline(&mu_, deadline)) break;  // timed out
  }
  if (out == nullptr) return last_event_;
  const std::uint64_t first = last_event_ - (kept_.size() + events_.size()) + 1;
  for (std::uint64_t n = std::max(after + 1, first); n <= last_event_; ++n) {
    const std::size_t i = n - first;
    if (i < kept_.size()) {
      out->emplace_back().ParseFromString(kept_[i]);
    } else {
      out->push_back(events_[i - kept_.size()]);
    }
  }
  return last_event_;
}

void EventFeed::KeepLast(std::size_t n) {
  absl::MutexLock lock(&mu_);
  while (!kept_.empty() && kept_.size() + events_.size() > n) kept_.erase(kept_.begin());
  while (events_.size() > n) events_.pop_front();
  for (const v1::SessionEvent& e : events_) e.SerializeToString(&kept_.emplace_back());
  std::deque<v1::SessionEvent>().swap(events_);
  kept_.shrink_to_fit();
}

void EventFeed::Wake() const { cv_.SignalAll(); }

}  // namespace ferret::server
