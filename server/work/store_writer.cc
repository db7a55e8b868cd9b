#include "server/work/store_writer.h"

#include <utility>

#include "server/work/steady_deadline.h"

namespace ferret::server {

StoreWriter::StoreWriter(std::chrono::milliseconds delay)
    : delay_(delay), thread_([this] { Loop(); }) {}

StoreWriter::~StoreWriter() { Flush(); }

std::future<absl::Status> StoreWriter::Post(std::function<absl::Status()> write) {
  Entry entry{std::move(write), {}, std::chrono::steady_clock::now() + delay_};
  std::future<absl::Status> done = entry.done.get_future();
  {
    absl::MutexLock lock(&mu_);
    if (!stopping_) {
      queue_.push_back(std::move(entry));
      return done;
    }
  }
  entry.done.set_value(entry.write());
  return done;
}

void StoreWriter::Flush() {
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
  }
  if (thread_.joinable()) thread_.join();
}

std::size_t StoreWriter::pending() const {
  absl::MutexLock lock(&mu_);
  return queue_.size() + running_;
}

void StoreWriter::Loop() {
  absl::MutexLock lock(&mu_);
  while (true) {
    mu_.Await(absl::Condition(this, &StoreWriter::StoppingOrQueued));
    if (queue_.empty()) return;  // stopping, and everything queued has run
    if (!stopping_ &&
        mu_.AwaitWithDeadline(absl::Condition(&stopping_), AbslDeadline(queue_.front().due))) {
      continue;  // Flush(): the rest runs at once
    }
    Entry entry = std::move(queue_.front());
    queue_.pop_front();
    ++running_;
    mu_.Unlock();
    absl::Status status = entry.write();
    mu_.Lock();
    --running_;
    // Reported once counted out, so that pending() is 0 when the last future is ready.
    entry.done.set_value(std::move(status));
  }
}

}  // namespace ferret::server
