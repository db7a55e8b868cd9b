#include "server/work/planning_pool.h"

#include <algorithm>
#include <chrono>
#include <exception>

#include <sys/resource.h>
#include <unistd.h>

#include <fmt/format.h>

namespace ferret::server {

namespace {
constexpr std::chrono::milliseconds kPollInterval{10};
}  // namespace

PlanningPool::PlanningPool(int workers, int max_queued, int nice)
    : slots_(std::max(1, workers)), max_queued_(max_queued), nice_(std::max(0, nice)) {
  for (int i = 0; i < slots_; ++i) threads_.emplace_back([this] { WorkerLoop(); });
}

PlanningPool::~PlanningPool() {
  Shutdown();
  for (std::thread& t : threads_) t.join();
}

void PlanningPool::Shutdown() {
  {
    absl::MutexLock lock(&mu_);
    shutdown_ = true;
  }
  work_cv_.SignalAll();
}

int PlanningPool::queued() const {
  absl::MutexLock lock(&mu_);
  return static_cast<int>(queue_.size());
}

void PlanningPool::PollWatchedLocked() {
  const auto now = std::chrono::steady_clock::now();
  if (now - last_poll_ < kPollInterval) return;
  last_poll_ = now;
  for (Watched* w : watched_) {
    if (!w->cancel_flag->load() && (*w->cancelled)()) w->cancel_flag->store(true);
  }
}

namespace {

// A job's exception, were one to escape (std::bad_alloc from a tree's growth), becomes the
// job's status: it must neither unwind through the pool's bookkeeping nor end a worker.
absl::Status RunGuarded(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const std::exception& e) {
    return absl::InternalError(fmt::format("planning failed: {}", e.what()));
  } catch (...) {
    return absl::InternalError("planning failed: an unknown exception");
  }
  return absl::OkStatus();
}

}  // namespace

void PlanningPool::WorkerLoop() {
  if (nice_ > 0) {
    // Below the thread that made the pool, by nice_ (the process may run niced already).
    const auto tid = static_cast<id_t>(::gettid());
    (void)setpriority(PRIO_PROCESS, tid, std::min(19, getpriority(PRIO_PROCESS, tid) + nice_));
  }
  absl::MutexLock lock(&mu_);
  while (true) {
    if (queue_.empty() || running_ >= slots_) {
      // Stays while inline jobs run, even shut down: their cancellation is watched from here.
      if (shutdown_ && queue_.empty() && watched_.empty()) return;
      if (watched_.empty()) {
        work_cv_.Wait(&mu_);
      } else {
        work_cv_.WaitWithTimeout(&mu_, absl::FromChrono(kPollInterval));
        PollWatchedLocked();
      }
      continue;
    }
    std::shared_ptr<Job> job = queue_.front();
    queue_.pop_front();
    job->started = true;
    job->started_at = std::chrono::steady_clock::now();
    ++running_;
    ++in_flight_;
    mu_.Unlock();
    absl::Status ran = RunGuarded(job->fn);
    mu_.Lock();
    --running_;
    --in_flight_;
    job->status = std::move(ran);
    job->finished = true;
    done_cv_.SignalAll();
  }
}

absl::Status PlanningPool::Run(std::function<void()> fn, const std::function<bool()>& cancelled,
                               std::atomic<bool>* cancel_flag, double* queue_seconds) {
  absl::MutexLock lock(&mu_);
  if (shutdown_) return absl::UnavailableError("the server is shutting down");
  if (nice_ == 0 && queue_.empty() && running_ < slots_) {
    // A free slot and nobody before us: run here.
    ++running_;
    ++in_flight_;
    Watched watch{&cancelled, cancel_flag};
    const bool watching = cancelled && cancel_flag != nullptr;
    if (watching) {
      watched_.push_back(&watch);
      // Idle workers wait without a timeout while nothing is watched: wake them to poll.
      if (watched_.size() == 1) work_cv_.SignalAll();
    }
    mu_.Unlock();
    absl::Status ran = RunGuarded(fn);
    mu_.Lock();
    if (watching) watched_.erase(std::find(watched_.begin(), watched_.end(), &watch));
    --running_;
    --in_flight_;
    // The slot is free again for a queued job, or a shut-down worker may now leave.
    if (!queue_.empty() || shutdown_) work_cv_.SignalAll();
    if (queue_seconds) *queue_seconds = 0.0;
    return ran;
  }
  // Jobs a free slot's worker is about to take do not wait: with niced workers every job passes
  // through the queue.
  if (static_cast<int>(queue_.size()) - std::max(0, slots_ - running_) >= max_queued_) {
    return absl::ResourceExhaustedError(
        fmt::format("limit max_queued_steps = {} reached: {} steps wait for {} planning workers",
                    max_queued_, queue_.size(), slots_));
  }
  auto job = std::make_shared<Job>();
  job->fn = std::move(fn);
  job->enqueued = std::chrono::steady_clock::now();
  queue_.push_back(job);
  work_cv_.Signal();
  while (!job->finished) {
    done_cv_.WaitWithTimeout(&mu_, absl::FromChrono(kPollInterval));
    if (job->finished) break;
    if (cancelled && cancelled()) {
      if (!job->started) {
        queue_.erase(std::find(queue_.begin(), queue_.end(), job));
        return absl::CancelledError("the client went away before planning started");
      }
      if (cancel_flag) cancel_flag->store(true);
    }
  }
  if (queue_seconds) {
    *queue_seconds = std::chrono::duration<double>(job->started_at - job->enqueued).count();
  }
  return job->status;
}

}  // namespace ferret::server
