// ThreadTeam: helper threads kept for a planner's lifetime, so that a parallel search does not
// create and join threads on every Plan (a server steps such a session many times a second; a
// thread created per Plan began searching 0.2-1.4 ms after the caller on RockSample(7,8)). The
// helpers sleep on an absl::CondVar between rounds.
//
// Thread-safety: Run() is called by one thread at a time (the planner's caller).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace ferret::planner::internal {

class ThreadTeam {
 public:
  // `helpers` >= 0 threads besides the caller.
  explicit ThreadTeam(int helpers);
  ~ThreadTeam();  // joins the helpers; precondition: no Run() in progress
  ThreadTeam(const ThreadTeam&) = delete;
  ThreadTeam& operator=(const ThreadTeam&) = delete;

  // Calls job(0) on the calling thread and job(i) on helper i for i in 1..helpers, and returns
  // when every call has returned.
  void Run(const std::function<void(std::size_t)>& job) ABSL_LOCKS_EXCLUDED(mu_);

  int helpers() const { return static_cast<int>(threads_.size()); }

 private:
  void Loop(std::size_t index) ABSL_LOCKS_EXCLUDED(mu_);

  absl::Mutex mu_;
  absl::CondVar start_cv_;
  absl::CondVar done_cv_;
  const std::function<void(std::size_t)>* job_ ABSL_GUARDED_BY(mu_) = nullptr;
  std::uint64_t round_ ABSL_GUARDED_BY(mu_) = 0;
  int running_ ABSL_GUARDED_BY(mu_) = 0;
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;
};

}  // namespace ferret::planner::internal
