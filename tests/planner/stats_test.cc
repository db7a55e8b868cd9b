#include "planner/stats.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace ferret::planner {
namespace {

TEST(StatsTest, MeanWithCi95UsesStudentsT) {
  const MeanCi s = MeanWithCi95({1.0, 2.0, 3.0});
  EXPECT_DOUBLE_EQ(s.mean, 2.0);
  // sd 1, n 3, t(2) = 4.303.
  EXPECT_NEAR(s.ci95, 4.303 / std::sqrt(3.0), 1e-9);
  EXPECT_EQ(MeanWithCi95({5.0}).ci95, 0.0);
}

TEST(StatsTest, PairedDifferenceComparesTrialByTrial) {
  // A planner 10 better on every trial, with trial-to-trial spread far larger than 10: the
  // paired interval is exactly 0 wide, the difference of the means would not be.
  const std::vector<double> theirs = {1000.0, 5000.0, 9000.0, 3000.0};
  std::vector<double> mine = theirs;
  for (double& v : mine) v += 10.0;
  const PairedDifference p = Paired(mine, theirs);
  EXPECT_EQ(p.trials, 4);
  EXPECT_DOUBLE_EQ(p.difference.mean, 10.0);
  EXPECT_DOUBLE_EQ(p.difference.ci95, 0.0);
  EXPECT_EQ(p.higher, 4);
  EXPECT_EQ(p.lower, 0);
  EXPECT_EQ(p.equal, 0);
}

TEST(StatsTest, PairedDifferenceSkipsTrialsEitherSideLacks) {
  const double nan = std::nan("");
  const PairedDifference p = Paired({1.0, nan, 5.0, 2.0, 7.0}, {1.0, 3.0, nan, 4.0});
  EXPECT_EQ(p.trials, 2);  // trials 0 and 3; trial 4 has no partner
  EXPECT_DOUBLE_EQ(p.difference.mean, -1.0);
  EXPECT_EQ(p.higher, 0);
  EXPECT_EQ(p.lower, 1);
  EXPECT_EQ(p.equal, 1);
}

}  // namespace
}  // namespace ferret::planner
