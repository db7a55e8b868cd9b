#include "planner/stop_condition.h"

#include <atomic>
#include <chrono>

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

TEST(StopConditionTest, NoLimitNeverStops) {
  EXPECT_FALSE(StopCondition().ShouldStop(~0ULL - 1));
  EXPECT_FALSE(StopCondition().has_deadline());
}

}  // namespace
}  // namespace ferret::planner
