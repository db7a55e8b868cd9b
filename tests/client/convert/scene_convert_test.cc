#include "client/convert/scene_convert.h"

#include <gtest/gtest.h>

namespace ferret::client {
namespace {

TEST(SceneConvertTest, PlannerNamesAreTheToolsNames) {
  v1::PlannerKind k = v1::PLANNER_KIND_UNSPECIFIED;
  ASSERT_TRUE(PlannerKindFromName("gpomcp_ucb1", &k));
  EXPECT_EQ(k, v1::PLANNER_KIND_GPOMCP_UCB1);
  ASSERT_TRUE(PlannerKindFromName("pomcp_f", &k));
  EXPECT_EQ(k, v1::PLANNER_KIND_POMCP_F);
  EXPECT_FALSE(PlannerKindFromName("unspecified", &k));
  EXPECT_FALSE(PlannerKindFromName("alphazero", &k));
  EXPECT_FALSE(PlannerKindFromName("", &k));
  EXPECT_EQ(k, v1::PLANNER_KIND_POMCP_F);  // untouched on failure
}

}  // namespace
}  // namespace ferret::client
