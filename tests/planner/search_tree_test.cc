#include "planner/search_tree.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <random>
#include <string>
#include <utility>
#include <vector>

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

// A tree grown the way a search grows it: nodes expanded out of creation order (so action
// ranges are not in the order of their belief nodes), some actions with more children than
// the scan limit (so lookups go through the hash map).
SearchTree RandomTree(std::uint32_t seed, int steps) {
  std::mt19937 g(seed);
  SearchTree tree;
  tree.Clear();
  std::vector<NodeId> unexpanded = {tree.root()};
  std::vector<std::uint32_t> actions;
  for (int i = 0; i < steps; ++i) {
    if (!unexpanded.empty() && (actions.empty() || g() % 3 == 0)) {
      const std::size_t k = g() % unexpanded.size();
      const NodeId v = unexpanded[k];
      unexpanded.erase(unexpanded.begin() + static_cast<std::ptrdiff_t>(k));
      const int n = 1 + static_cast<int>(g() % 4);
      ActionList legal;
      for (int a = 0; a < n; ++a) legal.push_back(static_cast<Action>(a * 3 + 1));
      EXPECT_TRUE(tree.Expand(v, legal, {}, 0, 0));
      for (std::uint32_t q = tree.v(v).first_q; q < tree.v(v).first_q + tree.v(v).num_q; ++q) {
        tree.q(q).visits = g() % 1000;
        tree.q(q).value = static_cast<double>(g() % 10000) / 7.0;
        tree.q(q).approximate = g() % 5;
        actions.push_back(q);
      }
    } else {
      const std::uint32_t q = actions[g() % actions.size()];
      const auto obs = static_cast<ObservationId>(g() % 24);
      if (tree.FindChild(q, obs) != kNoNode) continue;
      const NodeId c = tree.AddChild(q, obs);
      tree.v(c).visits = g() % 500;
      unexpanded.push_back(c);
    }
  }
  return tree;
}

// The subtree below `v` as text: counts, values, actions and children by observation.
std::string Describe(const SearchTree& t, NodeId v,
                     const std::function<ObservationId(ObservationId)>& obs) {
  std::string out = fmt::format("v{}(", t.v(v).visits);
  const VNode& vn = t.v(v);
  for (std::uint32_t q = vn.first_q; q < vn.first_q + vn.num_q; ++q) {
    const QNode& qn = t.q(q);
    out += fmt::format("a{}:{}/{}/{}[", qn.action, qn.visits, qn.value, qn.approximate);
    std::vector<std::pair<ObservationId, NodeId>> children;
    for (NodeId c = qn.first_child; c != kNoNode; c = t.v(c).next_sibling) {
      children.emplace_back(obs(t.v(c).obs), c);
      EXPECT_EQ(t.FindChild(q, t.v(c).obs), c);
    }
    std::sort(children.begin(), children.end());
    for (const auto& [o, c] : children) out += fmt::format("{}={}", o, Describe(t, c, obs));
    out += ']';
  }
  out += ')';
  return out;
}

TEST(SearchTreeTest, RerootKeepsEverySubtreeOfALargeTreeExactly) {
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    SearchTree tree = RandomTree(seed, 3000);
    // Reroot twice, at a child of the root and then at one of its children, as moves do.
    for (int move = 0; move < 2; ++move) {
      const VNode& root = tree.v(tree.root());
      NodeId child = kNoNode;
      for (std::uint32_t q = root.first_q; q < root.first_q + root.num_q && child == kNoNode; ++q) {
        child = tree.q(q).first_child;
      }
      if (child == kNoNode) break;
      const std::string before = Describe(tree, child, [](ObservationId o) { return o; });
      std::vector<ObservationId> old_ids;
      tree.Reroot(child, &old_ids);
      EXPECT_EQ(tree.root(), 0u);
      EXPECT_EQ(Describe(tree, tree.root(), [&](ObservationId o) { return old_ids.at(o); }), before)
          << "seed " << seed << " move " << move;
      std::vector<ObservationId> sorted = old_ids;
      std::sort(sorted.begin(), sorted.end());
      EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end());
    }
  }
}

TEST(SearchTreeTest, ARerootedTreeGrowsBackWithoutNewMemory) {
  SearchTree tree = RandomTree(7, 20000);
  const std::size_t vnodes = tree.num_vnodes(), qnodes = tree.num_qnodes();
  std::vector<ObservationId> old_ids;
  const VNode& root = tree.v(tree.root());
  tree.Reroot(tree.q(root.first_q).first_child, &old_ids);
  ASSERT_LT(tree.num_nodes(), vnodes + qnodes);
  const std::size_t bytes = tree.MemoryBytes();
  // Grown again to as many belief and action nodes as before (at most kScanLimit children per
  // action, so that the hash map is not needed), it holds no more memory than it kept.
  std::uint32_t q = 0;
  ObservationId o = 1000;
  while (tree.num_vnodes() < vnodes) {
    while (tree.q(q).num_children >= SearchTree::kScanLimit) ++q;
    ASSERT_NE(tree.AddChild(q, o++), kNoNode);
  }
  for (NodeId v = 0; v < tree.num_vnodes() && tree.num_qnodes() < qnodes; ++v) {
    if (tree.v(v).num_q > 0) continue;
    ActionList legal;
    for (Action a = 0; a < 4 && tree.num_qnodes() + legal.size() < qnodes; ++a) legal.push_back(a);
    ASSERT_TRUE(tree.Expand(v, legal, {}, 0, 0));
  }
  ASSERT_EQ(tree.num_vnodes(), vnodes);
  ASSERT_EQ(tree.num_qnodes(), qnodes);
  EXPECT_EQ(tree.MemoryBytes(), bytes);
}

TEST(ObservationTableTest, RenumberKeepsTheNamedObservationsInTheirNewOrder) {
  ObservationTable<std::uint64_t> table;
  for (std::uint64_t o : {10ULL, 20ULL, 30ULL, 40ULL, 50ULL}) table.Intern(o);
  table.Renumber({3, 0, 4});
  ASSERT_EQ(table.size(), 3u);
  EXPECT_EQ(table.Get(0), 40u);
  EXPECT_EQ(table.Get(1), 10u);
  EXPECT_EQ(table.Get(2), 50u);
  for (ObservationId id = 0; id < table.size(); ++id) {
    ObservationId back;
    ASSERT_TRUE(table.Find(table.Get(id), &back));
    EXPECT_EQ(back, id);
  }
  ObservationId unused;
  EXPECT_FALSE(table.Find(20, &unused));
  EXPECT_FALSE(table.Find(30, &unused));
  EXPECT_EQ(table.Intern(20), 3u);  // a dropped observation comes back with a new id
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
