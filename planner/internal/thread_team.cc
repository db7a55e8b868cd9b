#include "planner/internal/thread_team.h"

namespace ferret::planner::internal {

ThreadTeam::ThreadTeam(int helpers) {
  threads_.reserve(static_cast<std::size_t>(helpers > 0 ? helpers : 0));
  for (int i = 1; i <= helpers; ++i) {
    threads_.emplace_back([this, i] { Loop(static_cast<std::size_t>(i)); });
  }
}

ThreadTeam::~ThreadTeam() {
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  start_cv_.SignalAll();
  for (std::thread& t : threads_) t.join();
}

void ThreadTeam::Run(const std::function<void(std::size_t)>& job) {
  {
    absl::MutexLock lock(&mu_);
    job_ = &job;
    running_ = static_cast<int>(threads_.size());
    ++round_;
  }
  start_cv_.SignalAll();
  job(0);
  absl::MutexLock lock(&mu_);
  while (running_ != 0) done_cv_.Wait(&mu_);
  job_ = nullptr;
}

void ThreadTeam::Loop(std::size_t index) {
  std::uint64_t seen = 0;
  absl::MutexLock lock(&mu_);
  while (true) {
    while (!stop_ && round_ == seen) start_cv_.Wait(&mu_);
    if (stop_) return;
    seen = round_;
    const std::function<void(std::size_t)>* job = job_;
    mu_.Unlock();
    (*job)(index);
    mu_.Lock();
    if (--running_ == 0) done_cv_.Signal();
  }
}

}  // namespace ferret::planner::internal
