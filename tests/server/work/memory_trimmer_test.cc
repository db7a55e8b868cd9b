#include "server/work/memory_trimmer.h"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <thread>

#include <gtest/gtest.h>

namespace ferret::server {
namespace {

using std::chrono::milliseconds;

// Waits (up to 10 s, the machines are shared) until `count` of `trimmer` (trims or skipped)
// reaches `n`.
bool WaitFor(const MemoryTrimmer& trimmer, std::uint64_t (MemoryTrimmer::*count)() const,
             std::uint64_t n) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while ((trimmer.*count)() < n) {
    if (std::chrono::steady_clock::now() > give_up) return false;
    std::this_thread::sleep_for(milliseconds(5));
  }
  return true;
}
bool WaitForTrims(const MemoryTrimmer& trimmer, std::uint64_t n) {
  return WaitFor(trimmer, &MemoryTrimmer::trims, n);
}
bool WaitForSkips(const MemoryTrimmer& trimmer, std::uint64_t n) {
  return WaitFor(trimmer, &MemoryTrimmer::skipped, n);
}

TEST(MemoryTrimmerTest, ABurstOfClosesTrimsOnceAfterTheLast) {
  MemoryTrimmer trimmer(milliseconds(50));
  for (int i = 0; i < 64; ++i) trimmer.SessionClosed();
  ASSERT_TRUE(WaitForTrims(trimmer, 1));
  std::this_thread::sleep_for(milliseconds(200));
  EXPECT_EQ(trimmer.trims(), 1u);
  trimmer.SessionClosed();  // a later close trims again
  EXPECT_TRUE(WaitForTrims(trimmer, 2));
}

// While robots step, what a closed session freed is for the next sessions: the trim waits
// until the steps stop.
TEST(MemoryTrimmerTest, StepsHoldTheTrimBackUntilTheyStop) {
  MemoryTrimmer trimmer(milliseconds(500));
  trimmer.SessionClosed();
  const auto stepping_until = std::chrono::steady_clock::now() + milliseconds(1500);
  while (std::chrono::steady_clock::now() < stepping_until) {
    trimmer.StepEnded();
    std::this_thread::sleep_for(milliseconds(10));
  }
  EXPECT_EQ(trimmer.trims(), 0u);
  EXPECT_TRUE(WaitForTrims(trimmer, 1));
}

// A robot that closes its session and opens the next one takes the freed memory again: no
// trim for that. One is due once at most half of the sessions open at the busiest close are
// left, counted when the trim would run.
TEST(MemoryTrimmerTest, ClosesWhoseSessionsAreReplacedDoNotTrim) {
  std::atomic<int> open{8};
  MemoryTrimmer trimmer(milliseconds(50), [&open] { return open.load(); });
  for (std::uint64_t episode = 1; episode <= 3; ++episode) {
    open = 7;
    trimmer.SessionClosed();
    open = 8;  // the robot's next session
    ASSERT_TRUE(WaitForSkips(trimmer, episode));
  }
  EXPECT_EQ(trimmer.trims(), 0u);
  for (int left = 7; left >= 5; --left) {
    open = left;
    trimmer.SessionClosed();
  }
  ASSERT_TRUE(WaitForSkips(trimmer, 4));
  EXPECT_EQ(trimmer.trims(), 0u) << "5 of 8 still open";
  open = 4;
  trimmer.SessionClosed();
  ASSERT_TRUE(WaitForTrims(trimmer, 1)) << "4 of 8 left";
  // Counted from 4 now: the last of them closing trims again, two of them do not.
  open = 3;
  trimmer.SessionClosed();
  ASSERT_TRUE(WaitForSkips(trimmer, 5));
  EXPECT_EQ(trimmer.trims(), 1u);
  open = 0;
  trimmer.SessionClosed();
  EXPECT_TRUE(WaitForTrims(trimmer, 2));
}

TEST(MemoryTrimmerTest, NothingClosedNothingTrimmedAndStopsAtOnce) {
  auto trimmer = std::make_unique<MemoryTrimmer>(std::chrono::hours(1));
  std::this_thread::sleep_for(milliseconds(50));
  EXPECT_EQ(trimmer->trims(), 0u);
  trimmer->SessionClosed();  // due in an hour: the destructor must not wait for it
  trimmer.reset();
}

}  // namespace
}  // namespace ferret::server
