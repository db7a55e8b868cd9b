#include "server/work/perception_workers.h"

#include <algorithm>
#include <exception>

#include <fmt/format.h>

namespace ferret::server {

PerceptionWorkers::PerceptionWorkers(int threads) {
  const int n = std::max(1, threads);
  {
    absl::MutexLock lock(&mu_);
    busy_.assign(static_cast<std::size_t>(n), 0);
  }
  threads_.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) threads_.emplace_back([this, i] { Loop(i); });
}

bool PerceptionWorkers::Turn::Ready() const {
  if (pool->queue_.empty()) return pool->stopping_;
  for (std::size_t i = 0; i < pool->busy_.size(); ++i) {
    if (pool->busy_[i] == 0) return static_cast<int>(i) == index;
  }
  return false;
}

PerceptionWorkers::~PerceptionWorkers() {
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
  }
  for (std::thread& t : threads_) t.join();
}

absl::Status PerceptionWorkers::Run(const std::function<void()>& fn, double* wait_seconds) {
  auto job = std::make_shared<Job>();
  job->fn = &fn;
  job->enqueued = std::chrono::steady_clock::now();
  absl::MutexLock lock(&mu_);
  if (stopping_) return absl::UnavailableError("the server is shutting down");
  queue_.push_back(job);
  mu_.Await(absl::Condition(&job->finished));
  if (wait_seconds != nullptr) {
    *wait_seconds = std::chrono::duration<double>(job->started - job->enqueued).count();
  }
  return job->status;
}

void PerceptionWorkers::Loop(int index) {
  const Turn turn{this, index};
  const auto self = static_cast<std::size_t>(index);
  absl::MutexLock lock(&mu_);
  while (true) {
    mu_.Await(absl::Condition(&turn, &Turn::Ready));
    if (queue_.empty()) return;  // stopping, nothing left
    std::shared_ptr<Job> job = queue_.front();
    queue_.pop_front();
    job->started = std::chrono::steady_clock::now();
    busy_[self] = 1;
    mu_.Unlock();
    absl::Status status;
    try {
      (*job->fn)();
    } catch (const std::exception& e) {
      status = absl::InternalError(fmt::format("perception failed: {}", e.what()));
    } catch (...) {
      status = absl::InternalError("perception failed: an unknown exception");
    }
    mu_.Lock();
    busy_[self] = 0;
    job->status = std::move(status);
    job->finished = true;
  }
}

}  // namespace ferret::server
