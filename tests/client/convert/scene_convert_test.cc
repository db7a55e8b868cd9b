#include "client/convert/scene_convert.h"

#include <gtest/gtest.h>

#include "planner/object_search/planner_variant.h"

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

// The operator CLI names planners from the wire enum; every row of the planner table reads back
// as its wire value, and that value is shown as the row's name.
TEST(SceneConvertTest, EveryPlannerOfTheTableHasAWireValueTheCliNamesAlike) {
  for (const auto& v : planner::object_search::kPlannerVariants) {
    v1::PlannerKind k = v1::PLANNER_KIND_UNSPECIFIED;
    ASSERT_TRUE(PlannerKindFromName(v.name, &k)) << v.name;
    EXPECT_EQ(PlannerNameFromKind(k), v.name);
  }
  EXPECT_EQ(PlannerNameFromKind(v1::PLANNER_KIND_UNSPECIFIED), "default");
}

}  // namespace
}  // namespace ferret::client
