#include "server/work/commit_lead.h"

#include <limits>

#include <gtest/gtest.h>

namespace ferret::server {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

CommitLeadOptions Options() {
  CommitLeadOptions o;
  o.floor_seconds = 0.005;
  o.margin_seconds = 0.001;
  o.quantile = 0.95;
  o.max_share = 0.25;
  o.window = 20;
  return o;
}

TEST(CommitLeadTest, AFastStoreKeepsTheFloor) {
  CommitLead lead(Options());
  EXPECT_DOUBLE_EQ(lead.Seconds(0.05), 0.005);  // nothing recorded yet
  for (int i = 0; i < 50; ++i) lead.Record(0.002);
  EXPECT_DOUBLE_EQ(lead.Seconds(0.05), 0.005);
  EXPECT_DOUBLE_EQ(lead.Seconds(kInf), 0.005);
}

TEST(CommitLeadTest, SlowWritesMoveTheCommitmentEarlier) {
  CommitLead lead(Options());
  // 18 of 20 writes take 2 ms, two take 7 ms: the 95th percentile is 7 ms.
  for (int i = 0; i < 18; ++i) lead.Record(0.002);
  lead.Record(0.007);
  lead.Record(0.007);
  EXPECT_NEAR(lead.Seconds(0.05), 0.008, 1e-12);
  // A single slow write among twenty is below the percentile.
  CommitLead one(Options());
  for (int i = 0; i < 19; ++i) one.Record(0.002);
  one.Record(0.040);
  EXPECT_DOUBLE_EQ(one.Seconds(0.05), 0.005);
}

TEST(CommitLeadTest, TheLeadIsCappedByTheStepsPlanningTime) {
  CommitLead lead(Options());
  for (int i = 0; i < 20; ++i) lead.Record(0.030);
  EXPECT_NEAR(lead.Seconds(kInf), 0.031, 1e-12);
  EXPECT_NEAR(lead.Seconds(0.05), 0.0125, 1e-12);  // a quarter of 50 ms
  EXPECT_NEAR(lead.Seconds(1.0), 0.031, 1e-12);
  // Never below the floor, however short the step.
  EXPECT_DOUBLE_EQ(lead.Seconds(0.01), 0.005);
}

TEST(CommitLeadTest, TheLeadComesBackWhenTheStoreRecovers) {
  CommitLead lead(Options());
  for (int i = 0; i < 20; ++i) lead.Record(0.010);
  EXPECT_NEAR(lead.Seconds(kInf), 0.011, 1e-12);
  for (int i = 0; i < 18; ++i) lead.Record(0.001);
  EXPECT_NEAR(lead.Seconds(kInf), 0.011, 1e-12);  // two slow writes are still in the window
  lead.Record(0.001);
  EXPECT_DOUBLE_EQ(lead.Seconds(kInf), 0.005);
}

TEST(CommitLeadTest, OptionsAreValidated) {
  EXPECT_TRUE(Options().Validate().ok());
  auto bad = [](auto change) {
    CommitLeadOptions o = Options();
    change(o);
    return o.Validate().code();
  };
  EXPECT_EQ(bad([](CommitLeadOptions& o) { o.floor_seconds = 0.0; }),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(bad([](CommitLeadOptions& o) { o.margin_seconds = -1.0; }),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(bad([](CommitLeadOptions& o) { o.quantile = 0.0; }),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(bad([](CommitLeadOptions& o) { o.max_share = 1.0; }),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(bad([](CommitLeadOptions& o) { o.window = 0; }), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ferret::server
