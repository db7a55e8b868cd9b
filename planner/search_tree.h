// SearchTree: the POMCP search tree as two vectors of nodes addressed by integer ids (no
// pointers, no per-node allocation), with a node budget.
//
// Belief nodes (VNode) alternate with action nodes (QNode). A belief node's actions are
// contiguous in the action-node vector, allocated when the node is expanded. An action node's
// observation children form a singly linked list through VNode::next_sibling; once an action
// has more than kScanLimit children, lookups go through a hash map keyed by (action node,
// observation id) instead of the list.
//
// The tree is independent of the model: states live in the planner, observations are ids of
// an ObservationTable. Thread-safety: none; each search thread owns its tree.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "planner/model.h"
#include "planner/observation_table.h"
#include "world/page_allocator.h"

namespace ferret::planner {

using NodeId = std::uint32_t;
inline constexpr NodeId kNoNode = std::numeric_limits<NodeId>::max();

struct VNode {
  std::uint32_t visits = 0;
  std::uint32_t first_q = 0;  // index of the first action node
  std::uint32_t num_q = 0;    // 0 while not expanded
  ObservationId obs = 0;      // the observation that led here (undefined for the root)
  NodeId next_sibling = kNoNode;
  std::int32_t particle_slot = -1;  // planner-owned particle storage, -1 for none
};

// 24 bytes (most of a search's tree is action nodes): the action in 16 bits (models have at
// most SearchTree::kMaxActions), the children counted up to kMaxCountedChildren (the count
// only says whether lookups go through the hash map).
struct QNode {
  std::int16_t action = kNoAction;
  std::uint16_t num_children = 0;  // saturates at kMaxCountedChildren
  std::uint32_t visits = 0;
  double value = 0.0;  // mean discounted return of the simulations through this action
  NodeId first_child = kNoNode;
  // Visits that came from replayed histories whose observations the reuse approximation would
  // have changed (GPOMCP's belief distance: delta(b,a) ~ approximate / visits).
  std::uint32_t approximate = 0;
};
static_assert(sizeof(QNode) == 24);
inline constexpr std::uint16_t kMaxCountedChildren = 0xFFFF;

class SearchTree {
 public:
  static constexpr std::uint32_t kScanLimit = 8;
  // Action ids a tree holds: [0, kMaxActions) (QNode::action is 16 bits).
  static constexpr int kMaxActions = 0x7FFF;

  explicit SearchTree(std::size_t node_budget = 4'000'000) : node_budget_(node_budget) {}

  // Drops every node and makes a fresh, unexpanded root.
  void Clear();
  NodeId root() const { return root_; }

  // Expands `v` with one action node per entry of `legal`; entries also in `preferred` start
  // with (prior_count, prior_value). Returns false, changing nothing, when the budget would be
  // exceeded. Precondition: `v` is not expanded, `legal` is not empty and its actions are in
  // [0, kMaxActions).
  bool Expand(NodeId v, const ActionList& legal, const ActionList& preferred, int prior_count,
              double prior_value);

  // The child of action node `q` reached by observation `obs`, or kNoNode.
  NodeId FindChild(std::uint32_t q, ObservationId obs) const;
  // Adds that child (precondition: absent). kNoNode when the budget is exhausted.
  NodeId AddChild(std::uint32_t q, ObservationId obs);

  VNode& v(NodeId id) { return vnodes_[id]; }
  const VNode& v(NodeId id) const { return vnodes_[id]; }
  QNode& q(std::uint32_t id) { return qnodes_[id]; }
  const QNode& q(std::uint32_t id) const { return qnodes_[id]; }

  // The action node of `action` below `v`, or -1 when `v` lacks it.
  std::int64_t FindAction(NodeId v, Action action) const;

  // Makes the subtree below `new_root` the whole tree, in place: nodes keep their order (ids
  // are renumbered densely, every child's still above its parent's, siblings in the same
  // order) and observation ids are renumbered densely. `obs_old_ids` receives, for each new
  // observation id, the old one. Particle slots are reset to -1 everywhere. The vectors keep
  // their capacity, as Clear() does. Precondition: new_root is a node of this tree.
  void Reroot(NodeId new_root, std::vector<ObservationId>* obs_old_ids);

  std::size_t num_vnodes() const { return vnodes_.size(); }
  std::size_t num_qnodes() const { return qnodes_.size(); }
  std::size_t num_nodes() const { return vnodes_.size() + qnodes_.size(); }
  std::size_t node_budget() const { return node_budget_; }
  void set_node_budget(std::size_t n) { node_budget_ = n; }
  bool budget_reached() const { return budget_reached_; }
  void clear_budget_flag() { budget_reached_ = false; }
  std::size_t MemoryBytes() const;

 private:
  static std::uint64_t EdgeKey(std::uint32_t q, ObservationId obs) {
    return (static_cast<std::uint64_t>(q) << 32) | obs;
  }

  // Mapped apart from malloc's heaps once large (page_allocator.h), so that a freed tree goes
  // back to the system.
  world::PageVector<VNode> vnodes_;
  world::PageVector<QNode> qnodes_;
  // for actions past kScanLimit children
  absl::flat_hash_map<std::uint64_t, NodeId, absl::Hash<std::uint64_t>,
                      std::equal_to<std::uint64_t>,
                      world::PageAllocator<std::pair<const std::uint64_t, NodeId>>>
      edges_;
  // Reroot's old id -> new id maps, kept to reuse their memory.
  world::PageVector<std::uint32_t> new_v_, new_q_, new_obs_;
  NodeId root_ = kNoNode;
  std::size_t node_budget_;
  bool budget_reached_ = false;
};

}  // namespace ferret::planner
