#include "server/work/planning_pool.h"

#include <algorithm>
#include <chrono>

#include <fmt/format.h>

namespace ferret::server {

PlanningPool::PlanningPool(int workers, int max_queued) : max_queued_(max_queued) {
  for (int i = 0; i < std::max(1, workers); ++i) threads_.emplace_back([this] { WorkerLoop(); });
}

PlanningPool::~PlanningPool() {
  Shutdown();
  for (std::thread& t : threads_) t.join();
}

void PlanningPool::Shutdown() {
  {
    std::lock_guard lock(mu_);
    shutdown_ = true;
  }
  work_cv_.notify_all();
}

int PlanningPool::queued() const {
  std::lock_guard lock(mu_);
  return static_cast<int>(queue_.size());
}

void PlanningPool::WorkerLoop() {
  std::unique_lock lock(mu_);
  while (true) {
    work_cv_.wait(lock, [&] { return shutdown_ || !queue_.empty(); });
    if (queue_.empty()) return;  // shut down and drained
    std::shared_ptr<Job> job = queue_.front();
    queue_.pop_front();
    job->started = true;
    job->started_at = std::chrono::steady_clock::now();
    ++in_flight_;
    lock.unlock();
    job->fn();
    lock.lock();
    --in_flight_;
    job->finished = true;
    done_cv_.notify_all();
  }
}

absl::Status PlanningPool::Run(std::function<void()> fn, const std::function<bool()>& cancelled,
                               std::atomic<bool>* cancel_flag, double* queue_seconds) {
  auto job = std::make_shared<Job>();
  job->fn = std::move(fn);
  job->enqueued = std::chrono::steady_clock::now();
  std::unique_lock lock(mu_);
  if (shutdown_) return absl::UnavailableError("the server is shutting down");
  if (static_cast<int>(queue_.size()) >= max_queued_) {
    return absl::ResourceExhaustedError(
        fmt::format("limit max_queued_steps = {} reached: {} steps wait for {} planning workers",
                    max_queued_, queue_.size(), threads_.size()));
  }
  queue_.push_back(job);
  work_cv_.notify_one();
  while (!job->finished) {
    done_cv_.wait_for(lock, std::chrono::milliseconds(10));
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
  return absl::OkStatus();
}

}  // namespace ferret::server
