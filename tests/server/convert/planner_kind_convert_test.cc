// The wire enum ferret.v1.PlannerKind and the planner table (planner_variant.h) meet by name:
// a variant added to one and not the other must fail here, not at a robot's CreateSession.
#include <gtest/gtest.h>

#include "planner/object_search/planner_variant.h"
#include "server/convert/session_config_convert.h"

namespace ferret::server {
namespace {

namespace os = planner::object_search;

TEST(PlannerKindConvertTest, EveryWireValueHasAVariantAndBack) {
  const auto* e = v1::PlannerKind_descriptor();
  for (int i = 0; i < e->value_count(); ++i) {
    const auto wire = static_cast<v1::PlannerKind>(e->value(i)->number());
    auto kind = FromProto(wire);
    ASSERT_TRUE(kind.ok()) << e->value(i)->name() << ": " << kind.status();
    if (wire == v1::PLANNER_KIND_UNSPECIFIED) {
      EXPECT_EQ(*kind, os::PlannerKind::kGpomcp);
    } else {
      EXPECT_EQ(ToProto(*kind), wire) << e->value(i)->name();
    }
  }
}

TEST(PlannerKindConvertTest, EveryVariantHasAWireValue) {
  for (const os::PlannerVariant& v : os::kPlannerVariants) {
    const v1::PlannerKind wire = ToProto(v.kind);
    EXPECT_NE(wire, v1::PLANNER_KIND_UNSPECIFIED) << v.name;
    auto back = FromProto(wire);
    ASSERT_TRUE(back.ok()) << v.name;
    EXPECT_EQ(*back, v.kind) << v.name;
  }
}

}  // namespace
}  // namespace ferret::server
