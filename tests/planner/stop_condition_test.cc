#include "planner/stop_condition.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <optional>

#include <gtest/gtest.h>

#include "tests/planner/fake_clock.h"

namespace ferret::planner {
namespace {

TEST(StopConditionTest, SimulationBudget) {
  const StopCondition stop = StopCondition::Simulations(10);
  Termination why{};
  EXPECT_FALSE(stop.ShouldStop(9));
  EXPECT_TRUE(stop.ShouldStop(10, &why));
  EXPECT_EQ(why, Termination::kSimulations);
}

TEST(StopConditionTest, DeadlineFollowsTheInjectedClock) {
  FakeClock clock;
  const StopCondition stop = StopCondition::Seconds(0.5, clock);
  EXPECT_FALSE(stop.ShouldStop(1'000'000));
  EXPECT_DOUBLE_EQ(stop.SecondsLeft(), 0.5);
  clock.Advance(0.25);
  EXPECT_FALSE(stop.ShouldStop(0));
  clock.Advance(0.25);
  Termination why{};
  EXPECT_TRUE(stop.ShouldStop(0, &why));
  EXPECT_EQ(why, Termination::kDeadline);
  EXPECT_EQ(stop.SecondsLeft(), 0.0);
}

TEST(StopConditionTest, CancellationWinsOverEverything) {
  std::atomic<bool> cancel{false};
  StopCondition stop = StopCondition::Simulations(100);
  stop.SetCancelFlag(&cancel);
  EXPECT_FALSE(stop.ShouldStop(0));
  cancel = true;
  Termination why{};
  EXPECT_TRUE(stop.ShouldStop(0, &why));
  EXPECT_EQ(why, Termination::kCancelled);
}

TEST(StopConditionTest, ACommitmentFixesTheCountLeadSecondsBeforeTheDeadline) {
  FakeClock clock;
  std::atomic<bool> cancel{false};
  StopCondition stop = StopCondition::Seconds(0.1, clock);
  stop.SetCancelFlag(&cancel);
  int asked = 0;
  stop.SetCommitment(0.02, [&](const StopCondition::CommitPoint& p) {
    ++asked;
    EXPECT_EQ(p.simulations, 800u);
    EXPECT_NEAR(p.seconds_left, 0.02, 1e-9);
    EXPECT_EQ(p.max_simulations, StopCondition::kUnlimited);
    // 300 simulations since 0.06 s before the deadline, 0.04 s ago.
    EXPECT_NEAR(p.recent_rate, 300 / 0.04, 1e-6);
    return std::optional<std::uint64_t>(p.simulations + 150);
  });
  EXPECT_FALSE(stop.ShouldStop(10));
  clock.Advance(0.039);
  EXPECT_FALSE(stop.ShouldStop(400));  // 0.061 s left: not yet sampled
  clock.Advance(0.001);
  EXPECT_FALSE(stop.ShouldStop(500));  // sampled
  clock.Advance(0.039);
  EXPECT_FALSE(stop.ShouldStop(700));
  EXPECT_EQ(asked, 0);
  EXPECT_FALSE(stop.committed_simulations());
  clock.Advance(0.001);
  EXPECT_FALSE(stop.ShouldStop(800));
  EXPECT_EQ(asked, 1);
  EXPECT_EQ(stop.committed_simulations(), 950u);
  // Past the deadline: only the committed count ends the search now, and its simulations run
  // whole (nothing inside one is abandoned).
  clock.Advance(0.5);
  EXPECT_FALSE(stop.ShouldStop(949));
  EXPECT_FALSE(stop.MustAbandon());
  Termination why{};
  EXPECT_TRUE(stop.ShouldStop(950, &why));
  EXPECT_EQ(why, Termination::kSimulations);
  EXPECT_EQ(asked, 1);
}

TEST(StopConditionTest, ACancelEndsACommittedSearchBetweenSimulations) {
  FakeClock clock;
  std::atomic<bool> cancel{false};
  StopCondition stop;
  stop.SetMaxSimulations(1000).SetCancelFlag(&cancel);
  stop.SetCommitment(0.01, [](const StopCondition::CommitPoint& p) {
    return std::optional<std::uint64_t>(p.max_simulations);
  });
  EXPECT_FALSE(stop.ShouldStop(0));  // no deadline: committed at the first check
  EXPECT_EQ(stop.committed_simulations(), 1000u);
  cancel = true;
  EXPECT_FALSE(stop.MustAbandon());  // the simulation in progress runs to its end
  Termination why{};
  EXPECT_TRUE(stop.ShouldStop(37, &why));
  EXPECT_EQ(why, Termination::kCancelled);
}

TEST(StopConditionTest, AnUncommittedSearchAbandonsItsSimulationAtTheDeadlineOrACancel) {
  FakeClock clock;
  std::atomic<bool> cancel{false};
  StopCondition stop = StopCondition::Seconds(0.1, clock);
  stop.SetCancelFlag(&cancel);
  EXPECT_FALSE(stop.MustAbandon());
  clock.Advance(0.1);
  EXPECT_TRUE(stop.MustAbandon());
  StopCondition other;
  other.SetCancelFlag(&cancel);
  EXPECT_FALSE(other.MustAbandon());
  cancel = true;
  EXPECT_TRUE(other.MustAbandon());
}

TEST(StopConditionTest, ADeclinedCommitmentLeavesTheConditionAsItWas) {
  FakeClock clock;
  StopCondition stop = StopCondition::Seconds(0.1, clock);
  int asked = 0;
  stop.SetCommitment(0.05, [&](const StopCondition::CommitPoint&) {
    ++asked;
    return std::optional<std::uint64_t>();
  });
  clock.Advance(0.06);
  EXPECT_FALSE(stop.ShouldStop(5));
  clock.Advance(0.01);
  EXPECT_FALSE(stop.ShouldStop(6));
  EXPECT_EQ(asked, 1);
  EXPECT_FALSE(stop.committed_simulations());
  clock.Advance(0.05);
  Termination why{};
  EXPECT_TRUE(stop.ShouldStop(7, &why));
  EXPECT_EQ(why, Termination::kDeadline);
}

TEST(StopConditionTest, WithoutADeadlineTheCommitmentIsAskedAtOnceAndCappedByTheBudget) {
  StopCondition stop = StopCondition::Simulations(500);
  std::uint64_t told_max = 0;
  stop.SetCommitment(0.01, [&](const StopCondition::CommitPoint& p) {
    EXPECT_EQ(p.simulations, 0u);
    EXPECT_TRUE(std::isinf(p.seconds_left));
    EXPECT_EQ(p.recent_rate, 0.0);
    told_max = p.max_simulations;
    return std::optional<std::uint64_t>(p.max_simulations + 1000);
  });
  EXPECT_FALSE(stop.ShouldStop(0));
  EXPECT_EQ(told_max, 500u);
  EXPECT_EQ(stop.committed_simulations(), 500u);
  EXPECT_TRUE(stop.ShouldStop(500));
  // Copies share the commitment (the planner copies its condition per thread).
  const StopCondition copy = stop;
  EXPECT_EQ(copy.committed_simulations(), 500u);
}

TEST(StopConditionTest, NoLimitNeverStops) {
  EXPECT_FALSE(StopCondition().ShouldStop(~0ULL - 1));
  EXPECT_FALSE(StopCondition().has_deadline());
}

}  // namespace
}  // namespace ferret::planner
