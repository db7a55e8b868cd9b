#include "planner/search_tree.h"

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
    qn.action = a;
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
  ++qn.num_children;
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
  SearchTree out(node_budget_);
  absl::flat_hash_map<ObservationId, ObservationId> obs_map;
  obs_old_ids->clear();
  auto map_obs = [&](ObservationId old) {
    auto [it, inserted] = obs_map.try_emplace(old, static_cast<ObservationId>(obs_map.size()));
    if (inserted) obs_old_ids->push_back(old);
    return it->second;
  };

  // Depth-first copy with an explicit stack of (old vnode, new vnode).
  out.vnodes_.reserve(vnodes_.size());
  out.qnodes_.reserve(qnodes_.size());
  out.vnodes_.emplace_back();
  out.root_ = 0;
  std::vector<std::pair<NodeId, NodeId>> stack;
  stack.emplace_back(new_root, 0);
  while (!stack.empty()) {
    auto [old_v, new_v] = stack.back();
    stack.pop_back();
    const VNode& src = vnodes_[old_v];
    {
      VNode& dst = out.vnodes_[new_v];
      dst.visits = src.visits;
      dst.particle_slot = -1;
      dst.num_q = src.num_q;
      dst.first_q = static_cast<std::uint32_t>(out.qnodes_.size());
    }
    const std::uint32_t first_q = out.vnodes_[new_v].first_q;
    for (std::uint32_t i = 0; i < src.num_q; ++i) {
      QNode copy = qnodes_[src.first_q + i];
      copy.first_child = kNoNode;
      copy.num_children = 0;
      out.qnodes_.push_back(copy);
    }
    for (std::uint32_t i = 0; i < src.num_q; ++i) {
      const std::uint32_t new_q = first_q + i;
      for (NodeId c = qnodes_[src.first_q + i].first_child; c != kNoNode;
           c = vnodes_[c].next_sibling) {
        const NodeId nc = out.AddChild(new_q, map_obs(vnodes_[c].obs));
        stack.emplace_back(c, nc);
      }
    }
  }
  *this = std::move(out);
}

std::size_t SearchTree::MemoryBytes() const {
  return vnodes_.capacity() * sizeof(VNode) + qnodes_.capacity() * sizeof(QNode) +
         edges_.capacity() * (sizeof(std::uint64_t) + sizeof(NodeId) + 1);
}

}  // namespace ferret::planner
