#include "server/work/store_writer.h"

#include <utility>

#include <sys/resource.h>
#include <unistd.h>

namespace ferret::server {

StoreWriter::StoreWriter(int nice, std::chrono::milliseconds delay)
    : nice_(nice), delay_(delay), thread_([this] { Loop(); }) {}

StoreWriter::~StoreWriter() { Flush(); }

std::future<absl::Status> StoreWriter::Post(std::function<absl::Status()> write) {
  Entry entry{std::move(write), {}, std::chrono::steady_clock::now() + delay_};
  std::future<absl::Status> done = entry.done.get_future();
  {
    std::lock_guard lock(mu_);
    if (!stopping_) {
      queue_.push_back(std::move(entry));
      cv_.notify_one();
      return done;
    }
  }
  entry.done.set_value(entry.write());
  return done;
}

void StoreWriter::Flush() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
    cv_.notify_all();
  }
  if (thread_.joinable()) thread_.join();
}

std::size_t StoreWriter::pending() const {
  std::lock_guard lock(mu_);
  return queue_.size() + running_;
}

void StoreWriter::Loop() {
  if (nice_ > 0) (void)setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), nice_);
  std::unique_lock lock(mu_);
  while (true) {
    cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
    if (queue_.empty()) return;  // stopping, and everything queued has run
    if (!stopping_ && cv_.wait_until(lock, queue_.front().due, [this] { return stopping_; })) {
      continue;  // Flush(): the rest runs at once
    }
    Entry entry = std::move(queue_.front());
    queue_.pop_front();
    ++running_;
    lock.unlock();
    absl::Status status = entry.write();
    lock.lock();
    --running_;
    // Reported once counted out, so that pending() is 0 when the last future is ready.
    entry.done.set_value(std::move(status));
  }
}

}  // namespace ferret::server
