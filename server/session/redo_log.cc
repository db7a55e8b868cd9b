#include "server/session/redo_log.h"

namespace ferret::server {

double RedoLog::SecondsLocked() const {
  double total = 0.0;
  for (const auto& [sequence, seconds] : entries_) total += seconds;
  return total;
}

double RedoLog::Seconds() const {
  absl::MutexLock lock(&mu_);
  return SecondsLocked();
}

bool RedoLog::empty() const {
  absl::MutexLock lock(&mu_);
  return entries_.empty();
}

bool RedoLog::Below(double fraction) const {
  absl::MutexLock lock(&mu_);
  return SecondsLocked() < fraction * limit_seconds_;
}

void RedoLog::Append(std::uint64_t sequence, double seconds, double limit) {
  absl::MutexLock lock(&mu_);
  limit_seconds_ = limit;
  entries_.emplace_back(sequence, seconds);
}

void RedoLog::Clear(double limit) {
  absl::MutexLock lock(&mu_);
  limit_seconds_ = limit;
  entries_.clear();
}

void RedoLog::DropThrough(std::uint64_t sequence) {
  absl::MutexLock lock(&mu_);
  while (!entries_.empty() && entries_.front().first <= sequence) entries_.pop_front();
}

void RedoLog::Replace(std::deque<Entry> entries) {
  absl::MutexLock lock(&mu_);
  entries_ = std::move(entries);
}

}  // namespace ferret::server
