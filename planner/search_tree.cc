#include "planner/search_tree.h"

#include <algorithm>
#include <cassert>
#include <limits>
#include <utility>

namespace ferret::planner {

void SearchTree::Clear() {
  vnodes_.clear();
  qnodes_.clear();
  edges_.clear();
  vnodes_.emplace_back();
  root_ = 0;
  budget_reached_ = false;
}

bool SearchTree::Expand(NodeId v, const ActionList& legal, const ActionList& preferred,
                        int prior_count, double prior_value) {
  const auto n = static_cast<std::size_t>(legal.size());
  if (num_nodes() + n > node_budget_) {
    budget_reached_ = true;
    return false;
  }
  const auto first = static_cast<std::uint32_t>(qnodes_.size());
  for (Action a : legal) {
    QNode& qn = qnodes_.emplace_back();
    assert(a >= 0 && a < kMaxActions);
    qn.action = static_cast<std::int16_t>(a);
    if (prior_count > 0 && preferred.contains(a)) {
      qn.visits = static_cast<std::uint32_t>(prior_count);
      qn.value = prior_value;
    }
  }
  VNode& vn = vnodes_[v];
  vn.first_q = first;
  vn.num_q = static_cast<std::uint32_t>(n);
  return true;
}

NodeId SearchTree::FindChild(std::uint32_t q, ObservationId obs) const {
  const QNode& qn = qnodes_[q];
  if (qn.num_children > kScanLimit) {
    auto it = edges_.find(EdgeKey(q, obs));
    return it == edges_.end() ? kNoNode : it->second;
  }
  for (NodeId c = qn.first_child; c != kNoNode; c = vnodes_[c].next_sibling) {
    if (vnodes_[c].obs == obs) return c;
  }
  return kNoNode;
}

NodeId SearchTree::AddChild(std::uint32_t q, ObservationId obs) {
  if (num_nodes() + 1 > node_budget_) {
    budget_reached_ = true;
    return kNoNode;
  }
  const auto id = static_cast<NodeId>(vnodes_.size());
  VNode& child = vnodes_.emplace_back();
  child.obs = obs;
  QNode& qn = qnodes_[q];
  child.next_sibling = qn.first_child;
  qn.first_child = id;
  if (qn.num_children < kMaxCountedChildren) ++qn.num_children;
  if (qn.num_children == kScanLimit + 1) {
    for (NodeId c = id; c != kNoNode; c = vnodes_[c].next_sibling) {
      edges_.emplace(EdgeKey(q, vnodes_[c].obs), c);
    }
  } else if (qn.num_children > kScanLimit + 1) {
    edges_.emplace(EdgeKey(q, obs), id);
  }
  return id;
}

std::int64_t SearchTree::FindAction(NodeId v, Action action) const {
  const VNode& vn = vnodes_[v];
  for (std::uint32_t i = 0; i < vn.num_q; ++i) {
    if (qnodes_[vn.first_q + i].action == action) return vn.first_q + i;
  }
  return -1;
}

void SearchTree::Reroot(NodeId new_root, std::vector<ObservationId>* obs_old_ids) {
  // In place, so that the tree does not exist twice at each move and its vectors keep their
  // capacity (a copy into fresh vectors faulted its pages in again while the search grew it).
  // Every node's id is larger than its parent's (AddChild appends, and this keeps the order),
  // so one pass in id order from `new_root` reaches each kept node after its parent marked
  // it, and moving kept nodes down to their ranks never overwrites one not yet read.
  constexpr std::uint32_t kDropped = std::numeric_limits<std::uint32_t>::max();
  constexpr std::uint32_t kKept = kDropped - 1;
  new_v_.assign(vnodes_.size(), kDropped);
  new_q_.assign(qnodes_.size(), kDropped);
  new_v_[new_root] = kKept;
  std::uint32_t kept_v = 0;
  for (std::size_t v = new_root; v < vnodes_.size(); ++v) {
    if (new_v_[v] == kDropped) continue;
    new_v_[v] = kept_v++;
    const VNode& vn = vnodes_[v];
    for (std::uint32_t q = vn.first_q; q < vn.first_q + vn.num_q; ++q) {
      new_q_[q] = kKept;
      for (NodeId c = qnodes_[q].first_child; c != kNoNode; c = vnodes_[c].next_sibling) {
        assert(c > v);  // a child added before its parent would be missed
        new_v_[c] = kKept;
      }
    }
  }
  std::uint32_t kept_q = 0;
  for (std::uint32_t& id : new_q_) {
    if (id != kDropped) id = kept_q++;
  }

  // Observation ids, densely in order of first appearance (old id -> new id).
  std::uint32_t max_obs = 0;
  for (std::size_t v = new_root + 1; v < vnodes_.size(); ++v) {
    if (new_v_[v] != kDropped) max_obs = std::max(max_obs, vnodes_[v].obs);
  }
  new_obs_.assign(static_cast<std::size_t>(max_obs) + 1, kDropped);
  obs_old_ids->clear();

  for (std::size_t q = 0; q < qnodes_.size(); ++q) {
    if (new_q_[q] == kDropped) continue;
    QNode& dst = qnodes_[new_q_[q]];
    dst = qnodes_[q];
    if (dst.first_child != kNoNode) dst.first_child = new_v_[dst.first_child];
  }
  for (std::size_t v = new_root; v < vnodes_.size(); ++v) {
    if (new_v_[v] == kDropped) continue;
    VNode& dst = vnodes_[new_v_[v]];
    dst = vnodes_[v];
    dst.particle_slot = -1;
    dst.first_q = dst.num_q > 0 ? new_q_[dst.first_q] : 0;
    if (v == new_root) {
      dst.obs = 0;
      dst.next_sibling = kNoNode;
      continue;
    }
    if (dst.next_sibling != kNoNode) dst.next_sibling = new_v_[dst.next_sibling];
    std::uint32_t& obs = new_obs_[dst.obs];
    if (obs == kDropped) {
      obs = static_cast<std::uint32_t>(obs_old_ids->size());
      obs_old_ids->push_back(dst.obs);
    }
    dst.obs = obs;
  }
  vnodes_.resize(kept_v);
  qnodes_.resize(kept_q);
  root_ = 0;
  budget_reached_ = false;

  edges_.clear();
  for (std::uint32_t q = 0; q < kept_q; ++q) {
    if (qnodes_[q].num_children <= kScanLimit) continue;
    for (NodeId c = qnodes_[q].first_child; c != kNoNode; c = vnodes_[c].next_sibling) {
      edges_.emplace(EdgeKey(q, vnodes_[c].obs), c);
    }
  }
}

std::size_t SearchTree::MemoryBytes() const {
  return vnodes_.capacity() * sizeof(VNode) + qnodes_.capacity() * sizeof(QNode) +
         edges_.capacity() * (sizeof(std::uint64_t) + sizeof(NodeId) + 1) +
         (new_v_.capacity() + new_q_.capacity() + new_obs_.capacity()) * sizeof(std::uint32_t);
}

}  // namespace ferret::planner
