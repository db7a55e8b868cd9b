// ThreadTeam: helper threads kept for a planner's lifetime, so that a parallel search does not
// create and join threads on every Plan (a server steps such a session many times a second; a
// thread created per Plan began searching 0.2-1.4 ms after the caller on RockSample(7,8)). The
// helpers sleep on a condition variable between rounds.
//
// Thread-safety: Run() is called by one thread at a time (the planner's caller).
#pragma once

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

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
  void Run(const std::function<void(std::size_t)>& job);

  int helpers() const { return static_cast<int>(threads_.size()); }

 private:
  void Loop(std::size_t index);

  std::mutex mu_;
  std::condition_variable start_cv_;
  std::condition_variable done_cv_;
  const std::function<void(std::size_t)>* job_ = nullptr;
  std::uint64_t round_ = 0;
  int running_ = 0;
  bool stop_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace ferret::planner::internal
