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
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  start_cv_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void ThreadTeam::Run(const std::function<void(std::size_t)>& job) {
  {
    std::lock_guard lock(mu_);
    job_ = &job;
    running_ = static_cast<int>(threads_.size());
    ++round_;
  }
  start_cv_.notify_all();
  job(0);
  std::unique_lock lock(mu_);
  done_cv_.wait(lock, [this] { return running_ == 0; });
  job_ = nullptr;
}

void ThreadTeam::Loop(std::size_t index) {
  std::uint64_t seen = 0;
  std::unique_lock lock(mu_);
  while (true) {
    start_cv_.wait(lock, [&] { return stop_ || round_ != seen; });
    if (stop_) return;
    seen = round_;
    const std::function<void(std::size_t)>* job = job_;
    lock.unlock();
    (*job)(index);
    lock.lock();
    if (--running_ == 0) done_cv_.notify_one();
  }
}

}  // namespace ferret::planner::internal
