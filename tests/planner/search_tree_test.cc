#include "planner/search_tree.h"

#include <gtest/gtest.h>

#include "planner/observation_table.h"

namespace ferret::planner {
namespace {

ActionList Actions(std::initializer_list<Action> as) {
  ActionList l;
  for (Action a : as) l.push_back(a);
  return l;
}

TEST(SearchTreeTest, ExpandAppliesThePriorToPreferredActionsOnly) {
  SearchTree tree;
  tree.Clear();
  ASSERT_TRUE(tree.Expand(tree.root(), Actions({0, 1, 2}), Actions({2}), 10, 1.5));
  const VNode& root = tree.v(tree.root());
  ASSERT_EQ(root.num_q, 3u);
  EXPECT_EQ(tree.q(root.first_q + 0).visits, 0u);
  EXPECT_EQ(tree.q(root.first_q + 2).visits, 10u);
  EXPECT_EQ(tree.q(root.first_q + 2).value, 1.5);
  EXPECT_EQ(tree.FindAction(tree.root(), 1), root.first_q + 1);
  EXPECT_EQ(tree.FindAction(tree.root(), 7), -1);
}

TEST(SearchTreeTest, ChildrenAreFoundBeforeAndAfterTheHashThreshold) {
  SearchTree tree;
  tree.Clear();
  ASSERT_TRUE(tree.Expand(tree.root(), Actions({0}), {}, 0, 0));
  const std::uint32_t q = tree.v(tree.root()).first_q;
  std::vector<NodeId> ids;
  for (ObservationId o = 0; o < 40; ++o) {
    EXPECT_EQ(tree.FindChild(q, o), kNoNode);
    ids.push_back(tree.AddChild(q, o));
    for (ObservationId p = 0; p <= o; ++p) ASSERT_EQ(tree.FindChild(q, p), ids[p]) << o << " " << p;
  }
  EXPECT_EQ(tree.q(q).num_children, 40u);
}

TEST(SearchTreeTest, NodeBudgetStopsGrowthAndSaysSo) {
  SearchTree tree(20);
  tree.Clear();
  ASSERT_TRUE(tree.Expand(tree.root(), Actions({0, 1, 2, 3}), {}, 0, 0));  // 5 nodes
  const std::uint32_t q = tree.v(tree.root()).first_q;
  int added = 0;
  while (tree.AddChild(q, static_cast<ObservationId>(added)) != kNoNode) ++added;
  EXPECT_EQ(added, 15);
  EXPECT_EQ(tree.num_nodes(), 20u);
  EXPECT_TRUE(tree.budget_reached());
  EXPECT_FALSE(tree.Expand(1, Actions({0}), {}, 0, 0));
  EXPECT_EQ(tree.num_nodes(), 20u);
}

TEST(SearchTreeTest, RerootKeepsTheSubtreeAndItsCounts) {
  SearchTree tree;
  tree.Clear();
  ASSERT_TRUE(tree.Expand(tree.root(), Actions({0, 1}), {}, 0, 0));
  const std::uint32_t q1 = tree.v(tree.root()).first_q + 1;
  const NodeId keep = tree.AddChild(q1, 7);
  const NodeId other = tree.AddChild(q1, 8);
  tree.v(keep).visits = 42;
  tree.v(other).visits = 5;
  ASSERT_TRUE(tree.Expand(keep, Actions({3, 4}), {}, 0, 0));
  const std::uint32_t kq = tree.v(keep).first_q;
  tree.q(kq).visits = 30;
  tree.q(kq).value = 2.5;
  tree.q(kq + 1).visits = 12;
  const NodeId grandchild = tree.AddChild(kq, 9);
  tree.v(grandchild).visits = 30;

  std::vector<ObservationId> old_ids;
  tree.Reroot(keep, &old_ids);
  EXPECT_EQ(tree.num_vnodes(), 2u);
  EXPECT_EQ(tree.num_qnodes(), 2u);
  const VNode& root = tree.v(tree.root());
  EXPECT_EQ(root.visits, 42u);
  ASSERT_EQ(root.num_q, 2u);
  EXPECT_EQ(tree.q(root.first_q).action, 3);
  EXPECT_EQ(tree.q(root.first_q).visits, 30u);
  EXPECT_EQ(tree.q(root.first_q).value, 2.5);
  EXPECT_EQ(tree.q(root.first_q + 1).visits, 12u);
  ASSERT_EQ(old_ids.size(), 1u);
  EXPECT_EQ(old_ids[0], 9u);
  const NodeId c = tree.FindChild(root.first_q, 0);
  ASSERT_NE(c, kNoNode);
  EXPECT_EQ(tree.v(c).visits, 30u);
}

TEST(ObservationTableTest, IdsAndObservationsAgreeBothWays) {
  ObservationTable<std::uint64_t> table;
  for (std::uint64_t o : {5ULL, 9ULL, 5ULL, 1ULL << 40, 9ULL}) table.Intern(o);
  ASSERT_EQ(table.size(), 3u);
  for (ObservationId id = 0; id < table.size(); ++id) {
    ObservationId back;
    ASSERT_TRUE(table.Find(table.Get(id), &back));
    EXPECT_EQ(back, id);
  }
  EXPECT_EQ(table.Get(0), 5u);
  EXPECT_EQ(table.Get(2), 1ULL << 40);
  ObservationId unused;
  EXPECT_FALSE(table.Find(77, &unused));
}

}  // namespace
}  // namespace ferret::planner
