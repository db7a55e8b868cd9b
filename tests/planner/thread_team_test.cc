#include "planner/internal/thread_team.h"

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace ferret::planner::internal {
namespace {

TEST(ThreadTeamTest, EveryIndexRunsOnceOnItsOwnThreadAndTheCallerTakesIndexZero) {
  ThreadTeam team(3);
  std::mutex mu;
  std::vector<int> calls(4, 0);
  std::vector<std::thread::id> ids(4);
  team.Run([&](std::size_t i) {
    std::lock_guard lock(mu);
    ++calls[i];
    ids[i] = std::this_thread::get_id();
  });
  EXPECT_EQ(calls, (std::vector<int>{1, 1, 1, 1}));
  EXPECT_EQ(ids[0], std::this_thread::get_id());
  EXPECT_EQ(std::set<std::thread::id>(ids.begin(), ids.end()).size(), 4u);
}

TEST(ThreadTeamTest, LaterRunsReuseTheSameHelpersAndWaitForAllOfThem) {
  ThreadTeam team(2);
  std::vector<std::thread::id> first(3), later(3);
  team.Run([&](std::size_t i) { first[i] = std::this_thread::get_id(); });
  for (int round = 0; round < 50; ++round) {
    std::atomic<int> finished{0};
    team.Run([&](std::size_t i) {
      // The slowest member decides when Run returns.
      if (i == 2) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      later[i] = std::this_thread::get_id();
      ++finished;
    });
    ASSERT_EQ(finished.load(), 3) << "round " << round;
    ASSERT_EQ(later, first) << "round " << round;
  }
}

TEST(ThreadTeamTest, WithoutHelpersTheCallerRunsAlone) {
  ThreadTeam team(0);
  int calls = 0;
  team.Run([&](std::size_t i) {
    EXPECT_EQ(i, 0u);
    ++calls;
  });
  EXPECT_EQ(calls, 1);
}

}  // namespace
}  // namespace ferret::planner::internal
