#include "planner/trajectory_store.h"

#include <gtest/gtest.h>

#include <cstdint>

namespace ferret::planner {
namespace {

struct State {
  std::int64_t position = 0;
};
using Observation = std::int64_t;
using Store = TrajectoryStore<State, Observation>;

Store::Step StepOf(Action a, Observation o) {
  Store::Step s;
  s.action = a;
  s.observation = o;
  s.in_tree = true;
  return s;
}

TEST(TrajectoryStoreTest, HintedStartsShareOneCopyAndStaleHintsStillFindTheRightState) {
  Store store;
  store.Configure(false, std::size_t{1} << 20);
  ASSERT_TRUE(store.Begin(State{5}, 0));
  store.End();
  ASSERT_TRUE(store.Begin(State{5}, 0));
  store.End();
  EXPECT_EQ(store.num_states(), 1u);
  // The hint's list changed: hint 0 now stands for another state.
  ASSERT_TRUE(store.Begin(State{9}, 0));
  store.End();
  EXPECT_EQ(store.start_state(store.trajectory(2)).position, 9);
  // An unhinted start equal to a stored one reuses it.
  ASSERT_TRUE(store.Begin(State{5}));
  store.End();
  EXPECT_EQ(store.num_states(), 2u);
  EXPECT_EQ(store.start_state(store.trajectory(3)).position, 5);
}

TEST(TrajectoryStoreTest, KeepMatchingAdvancesEachDistinctStartOnce) {
  Store store;
  store.Configure(false, std::size_t{1} << 20);
  // Six trajectories from two start states; four begin with (action 1, observation 7).
  for (int k = 0; k < 6; ++k) {
    const State start{k % 2 == 0 ? 10 : 20};
    ASSERT_TRUE(store.Begin(start, static_cast<std::size_t>(k % 2)));
    store.Add(StepOf(k < 4 ? 1 : 2, 7), start);
    store.Add(StepOf(3, 100 + k), start);
    store.End();
  }
  int advances = 0;
  store.KeepMatching(
      1, 7, [](Observation a, Observation b) { return a == b; },
      [&](State& s, const Store::Step& first) {
        ++advances;
        s.position += first.action;
        return s.position != 21;  // the start at 20 cannot be advanced: its histories go
      });
  EXPECT_EQ(advances, 2);
  ASSERT_EQ(store.size(), 2u);
  for (std::size_t i = 0; i < store.size(); ++i) {
    const Store::Trajectory& t = store.trajectory(i);
    EXPECT_EQ(store.start_state(t).position, 11);
    ASSERT_EQ(t.num_steps, 1u);
    EXPECT_EQ(store.step(t, 0).action, 3);
  }
  EXPECT_EQ(store.step(store.trajectory(0), 0).observation, 100);
  EXPECT_EQ(store.step(store.trajectory(1), 0).observation, 102);
  EXPECT_EQ(store.num_states(), 1u);
}

TEST(TrajectoryStoreTest, KeepMatchingWithRecordedStatesKeepsTheStatesAfterEachStep) {
  Store store;
  store.Configure(true, std::size_t{1} << 24);
  // Trajectory k: start 1000k, steps (action k % 3, observation 7) then 4 more, each step
  // adding 1 to the state. Enough of them to span several chunks of steps.
  const std::int64_t n = 20000;
  for (std::int64_t k = 0; k < n; ++k) {
    State s{1000 * k};
    ASSERT_TRUE(store.Begin(s));
    for (int i = 0; i < 5; ++i) {
      ++s.position;
      store.Add(StepOf(i == 0 ? static_cast<Action>(k % 3) : 10 + i, i == 0 ? 7 : 100 * k + i), s);
    }
    store.End();
  }
  store.KeepMatching(
      1, 7, [](Observation a, Observation b) { return a == b; },
      [](State&, const Store::Step&) { return false; });
  ASSERT_EQ(store.size(), static_cast<std::size_t>((n + 1) / 3));
  for (std::size_t j = 0; j < store.size(); ++j) {
    const auto k = static_cast<std::int64_t>(3 * j + 1);
    const Store::Trajectory& t = store.trajectory(j);
    ASSERT_EQ(t.num_steps, 4u);
    // The new start is the state after the dropped first step.
    ASSERT_EQ(store.start_state(t).position, 1000 * k + 1) << j;
    for (std::uint32_t i = 0; i < 4; ++i) {
      ASSERT_EQ(store.step(t, i).observation, 100 * k + i + 1);
      ASSERT_EQ(store.state_after(t, i).position, 1000 * k + i + 2);
    }
  }
  // The store takes new trajectories after the compaction.
  ASSERT_TRUE(store.Begin(State{-1}));
  store.Add(StepOf(2, 3), State{-2});
  store.End();
  const Store::Trajectory& last = store.trajectory(store.size() - 1);
  EXPECT_EQ(store.start_state(last).position, -1);
  EXPECT_EQ(store.state_after(last, 0).position, -2);
  EXPECT_EQ(store.step(last, 0).observation, 3);
}

}  // namespace
}  // namespace ferret::planner
