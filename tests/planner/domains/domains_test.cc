#include <gtest/gtest.h>

#include "planner/domains/rocksample.h"
#include "planner/domains/tag.h"
#include "planner/domains/tiger.h"

namespace ferret::planner::domains {
namespace {

TEST(RockSampleTest, StandardLayoutAndRewards) {
  const RockSample m(7, 8);
  EXPECT_EQ(m.NumActions(), 13);
  EXPECT_EQ(m.start().x, 0);
  EXPECT_EQ(m.start().y, 3);
  EXPECT_EQ(m.RockAt(2, 0), 0);
  EXPECT_EQ(m.RockAt(1, 6), 7);
  Rng rng(1);
  RockSample::State s = m.SampleInitialState(rng);
  ActionList legal;
  m.LegalActions(s, legal);
  // At (0,3): north, east, south (no west, no rock here), 8 checks.
  EXPECT_EQ(legal.size(), 3 + 8);
  EXPECT_FALSE(legal.contains(RockSample::kWest));
  EXPECT_FALSE(legal.contains(RockSample::kSample));
  EXPECT_EQ(m.Step(s, RockSample::kWest, rng).reward, -100);
  EXPECT_EQ(m.Step(s, RockSample::kSample, rng).reward, -100);
  // Walk to rock 1 at (0,1) and sample it.
  m.Step(s, RockSample::kSouth, rng);
  m.Step(s, RockSample::kSouth, rng);
  ASSERT_EQ(m.RockAt(s.x, s.y), 1);
  const bool valuable = (s.valuable >> 1) & 1u;
  EXPECT_EQ(m.Step(s, RockSample::kSample, rng).reward, valuable ? 10 : -10);
  EXPECT_EQ(m.Step(s, RockSample::kSample, rng).reward, -100);  // already collected
  for (int i = 0; i < 6; ++i) EXPECT_FALSE(m.Step(s, RockSample::kEast, rng).terminal);
  const auto exit = m.Step(s, RockSample::kEast, rng);
  EXPECT_TRUE(exit.terminal);
  EXPECT_EQ(exit.reward, 10);
}

TEST(RockSampleTest, ChecksAreAccurateNearAndUpdateTheKnowledge) {
  const RockSample m(1, 1);
  Rng rng(3);
  for (int trial = 0; trial < 50; ++trial) {
    RockSample::State s = m.SampleInitialState(rng);
    const auto out = m.Step(s, RockSample::kFirstCheck, rng);
    EXPECT_EQ(out.observation, (s.valuable & 1u) ? RockSample::kGood : RockSample::kBad);
    EXPECT_EQ(s.measured[0], 1);
    EXPECT_FLOAT_EQ(s.prob_valuable[0], (s.valuable & 1u) ? 1.0f : 0.0f);
  }
}

TEST(TagTest, MapHas29CellsAndWallsBlock) {
  const Tag m;
  EXPECT_EQ(m.CellAt(0, 0), 0);
  EXPECT_EQ(m.CellAt(9, 1), 19);
  EXPECT_EQ(m.CellAt(5, 2), 20);
  EXPECT_EQ(m.CellAt(7, 4), 28);
  EXPECT_EQ(m.CellAt(4, 2), -1);
  for (int c = 0; c < Tag::kCells; ++c) EXPECT_EQ(m.CellAt(m.X(c), m.Y(c)), c);
  EXPECT_EQ(m.Move(0, Tag::kWest), 0);
  EXPECT_EQ(m.Move(0, Tag::kNorth), 10);
  EXPECT_EQ(m.Move(10, Tag::kNorth), 10);  // (0,1) has no cell above
  EXPECT_EQ(m.Move(15, Tag::kNorth), 20);
}

TEST(TagTest, TaggingRewards) {
  const Tag m;
  Rng rng(1);
  Tag::State s{5, 5};
  auto out = m.Step(s, Tag::kTag, rng);
  EXPECT_TRUE(out.terminal);
  EXPECT_EQ(out.reward, 10);
  s = {5, 9};
  out = m.Step(s, Tag::kTag, rng);
  EXPECT_FALSE(out.terminal);
  EXPECT_EQ(out.reward, -10);
  EXPECT_EQ(out.observation, s.robot == s.opponent ? Tag::kSeen : 5);
}

TEST(TigerTest, ValueIterationGivesTheKnownPolicy) {
  const TigerValues v = TigerValueIteration();
  EXPECT_GT(v.listen, v.open_left);
  EXPECT_DOUBLE_EQ(v.open_left, v.open_right);
  // Listening then deciding is worth more than guessing but less than knowing (+10).
  EXPECT_GT(v.listen, 0.0);
  EXPECT_LT(v.listen, 10.0);
}

}  // namespace
}  // namespace ferret::planner::domains
