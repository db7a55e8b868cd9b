#include "server/work/perception_workers.h"

#include <atomic>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace ferret::server {
namespace {

// Every frame is perceived on the workers' own threads (the point of them: one malloc arena's
// high-water mark), one worker's always on the same thread.
TEST(PerceptionWorkersTest, JobsRunOnTheWorkersThreadNotTheCallers) {
  PerceptionWorkers workers(1);
  std::set<std::thread::id> ran_on;
  for (int i = 0; i < 5; ++i) {
    double waited = -1.0;
    ASSERT_TRUE(workers.Run([&] { ran_on.insert(std::this_thread::get_id()); }, &waited).ok());
    EXPECT_GE(waited, 0.0);
  }
  ASSERT_EQ(ran_on.size(), 1u);
  EXPECT_NE(*ran_on.begin(), std::this_thread::get_id());
}

// One robot's frames, one after another, all go to the first thread (one arena's mark), even
// with more threads.
TEST(PerceptionWorkersTest, FramesOneAfterAnotherAllRunOnTheFirstThread) {
  PerceptionWorkers workers(3);
  std::set<std::thread::id> ran_on;
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(workers.Run([&] { ran_on.insert(std::this_thread::get_id()); }).ok());
  }
  EXPECT_EQ(ran_on.size(), 1u);
}

TEST(PerceptionWorkersTest, NoMoreJobsRunAtOnceThanThreadsAndEveryCallerGetsItsOwn) {
  PerceptionWorkers workers(2);
  std::atomic<int> running{0}, most{0}, done{0};
  std::vector<std::thread> callers;
  callers.reserve(6);
  for (int i = 0; i < 6; ++i) {
    callers.emplace_back([&] {
      const absl::Status s = workers.Run([&] {
        const int now = ++running;
        int seen = most.load();
        while (now > seen && !most.compare_exchange_weak(seen, now)) {
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        --running;
        ++done;
      });
      EXPECT_TRUE(s.ok()) << s;
    });
  }
  for (std::thread& t : callers) t.join();
  EXPECT_EQ(done.load(), 6);
  EXPECT_LE(most.load(), 2);
}

// A library's exception on a frame it could not take is that step's error, not the end of
// the worker or of the server.
TEST(PerceptionWorkersTest, AThrowingJobIsAnInternalErrorAndTheWorkerCarriesOn) {
  PerceptionWorkers workers(1);
  const absl::Status thrown = workers.Run([] { throw std::runtime_error("bad voxel grid"); });
  EXPECT_EQ(thrown.code(), absl::StatusCode::kInternal);
  EXPECT_NE(thrown.message().find("bad voxel grid"), std::string::npos);
  bool ran = false;
  EXPECT_TRUE(workers.Run([&] { ran = true; }).ok());
  EXPECT_TRUE(ran);
}

}  // namespace
}  // namespace ferret::server
