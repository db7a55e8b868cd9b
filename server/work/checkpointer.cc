#include "server/work/checkpointer.h"

#include <algorithm>
#include <chrono>
#include <string>
#include <utility>

#include <sys/resource.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include "server/work/steady_deadline.h"

namespace ferret::server {

Checkpointer::Checkpointer(LatencyRecorder* metrics, std::function<void()> maintain,
                           std::chrono::milliseconds delay)
    : metrics_(metrics),
      maintain_(std::move(maintain)),
      delay_(delay),
      thread_([this] { Loop(); }) {}

Checkpointer::~Checkpointer() { Flush(); }

void Checkpointer::Schedule(const std::shared_ptr<Checkpointable>& target) {
  {
    absl::MutexLock lock(&mu_);
    if (!stopping_) {
      const bool queued = std::any_of(queue_.begin(), queue_.end(), [&](const Entry& e) {
        return !e.target.owner_before(target) && !target.owner_before(e.target);
      });
      if (!queued) queue_.push_back({target, std::chrono::steady_clock::now() + delay_});
      return;
    }
  }
  Run(target, false);
}

void Checkpointer::Flush() {
  std::deque<Entry> left;
  {
    absl::MutexLock lock(&mu_);
    if (stopping_ && !thread_.joinable()) return;
    stopping_ = true;
  }
  if (thread_.joinable()) thread_.join();
  {
    absl::MutexLock lock(&mu_);
    left.swap(queue_);
  }
  for (const Entry& e : left) {
    if (auto target = e.target.lock()) Run(target, false);
  }
}

void Checkpointer::Loop() {
  // Background work: below the threads that answer robots and perceive (Linux: per-thread
  // nice), above the planning workers at their default nice of 19: their searches take every
  // cycle left, and a snapshot put off for long is taken on a step's answer (the redo limit).
  (void)setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), 10);
  absl::MutexLock lock(&mu_);
  while (true) {
    mu_.Await(absl::Condition(this, &Checkpointer::StoppingOrQueued));
    if (stopping_) return;  // Flush() runs what is left, without yielding
    if (mu_.AwaitWithDeadline(absl::Condition(&stopping_), AbslDeadline(queue_.front().due)))
      return;
    std::shared_ptr<Checkpointable> target = queue_.front().target.lock();
    queue_.pop_front();
    if (!target) continue;
    mu_.Unlock();
    Run(target, true);
    // Here, not in the commits: a WAL checkpoint copies megabytes and fsyncs the database file,
    // which a step's reply must not wait for.
    if (maintain_) maintain_();
    mu_.Lock();
  }
}

void Checkpointer::Run(const std::shared_ptr<Checkpointable>& target, bool may_yield) {
  const auto start = std::chrono::steady_clock::now();
  // Flush() runs on its caller's thread, which has not given up its priority.
  absl::StatusOr<bool> stored = target->Checkpoint(may_yield, may_yield ? &writes_ : nullptr);
  if (!stored.ok() && stored.status().code() != absl::StatusCode::kAborted) {
    spdlog::warn("checkpoint not stored: {}", std::string(stored.status().message()));
  }
  if (metrics_ != nullptr && !(stored.ok() && !*stored)) {
    const bool deferred = stored.status().code() == absl::StatusCode::kAborted;
    metrics_->Record(
        deferred ? "checkpoint_deferred" : "checkpoint",
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
        !stored.ok() && !deferred);
  }
}

}  // namespace ferret::server
