#include "planner/pomcp_options.h"

#include <gtest/gtest.h>

namespace ferret::planner {
namespace {

TEST(PomcpOptionsTest, DefaultsValidate) { EXPECT_TRUE(PomcpOptions{}.Validate().ok()); }

TEST(PomcpOptionsTest, BadValuesAreNamedWithTheRule) {
  PomcpOptions o;
  o.max_depth = -1;
  EXPECT_EQ(o.Validate().message(), "PomcpOptions::max_depth = -1, must be >= 1");
  o = {};
  o.threads = 0;
  EXPECT_EQ(o.Validate().message(), "PomcpOptions::threads = 0, must be in [1, 256]");
  o = {};
  o.rollout_min_discount = 1.5;
  EXPECT_EQ(o.Validate().message(), "PomcpOptions::rollout_min_discount = 1.5, must be in [0, 1)");
  o = {};
  o.record_states = true;
  EXPECT_EQ(o.Validate().message(),
            "PomcpOptions::record_states = true, needs record_trajectories");
  o = {};
  o.particles = 0;
  EXPECT_EQ(o.Validate().code(), absl::StatusCode::kInvalidArgument);
}

TEST(PomcpOptionsTest, KnowledgeParsesBothWays) {
  Knowledge k = Knowledge::kLegal;
  EXPECT_TRUE(ParseKnowledge("preferred", &k));
  EXPECT_EQ(k, Knowledge::kPreferred);
  EXPECT_EQ(ToString(k), "preferred");
  EXPECT_FALSE(ParseKnowledge("smart", &k));
  EXPECT_EQ(k, Knowledge::kPreferred);
}

}  // namespace
}  // namespace ferret::planner
