// ActionList is filled on the search's hot path; a push past its capacity must stop the process
// loudly in every build instead of writing past the array (it once read and wrote outside it in
// Release when a workspace had 300 base poses).
#include <gtest/gtest.h>

#include "planner/model.h"

namespace ferret::planner {
namespace {

TEST(ActionListTest, HoldsItsCapacity) {
  ActionList list;
  for (int i = 0; i < ActionList::kCapacity; ++i) list.push_back(i);
  EXPECT_EQ(list.size(), ActionList::kCapacity);
  EXPECT_EQ(list[ActionList::kCapacity - 1], ActionList::kCapacity - 1);
  EXPECT_TRUE(list.contains(17));
}

TEST(ActionListDeathTest, APushPastTheCapacityAborts) {
  ActionList list;
  for (int i = 0; i < ActionList::kCapacity; ++i) list.push_back(i);
  EXPECT_DEATH(list.push_back(0), "more than 256 actions");
}

}  // namespace
}  // namespace ferret::planner
