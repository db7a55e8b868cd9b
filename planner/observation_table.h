// ObservationTable: the two hash tables of the GPOMCP appendix (section G): observation -> id
// and id -> observation. The search tree stores only the small integer ids; observation nodes
// of an action are told apart by id, so splitting a node when replayed observations differ
// (Algorithm 3, line 14) is an id comparison.
//
// Thread-safety: none; each search thread owns its table.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "world/page_allocator.h"

namespace ferret::planner {

using ObservationId = std::uint32_t;

template <typename Observation>
class ObservationTable {
 public:
  // The id of `o`, adding it when new. Ids are dense, in order of first appearance.
  ObservationId Intern(const Observation& o) {
    auto [it, inserted] = ids_.try_emplace(o, static_cast<ObservationId>(values_.size()));
    if (inserted) values_.push_back(o);
    return it->second;
  }
  // The id of `o`, or false when it was never interned.
  bool Find(const Observation& o, ObservationId* id) const {
    auto it = ids_.find(o);
    if (it == ids_.end()) return false;
    *id = it->second;
    return true;
  }
  // Precondition: id < size().
  const Observation& Get(ObservationId id) const { return values_[id]; }
  std::size_t size() const { return values_.size(); }
  // Keeps only the observations `old_ids` names, renumbered: new id i is old id old_ids[i].
  // In place, keeping the tables' memory. Precondition: the ids are distinct and < size().
  void Renumber(const std::vector<ObservationId>& old_ids) {
    constexpr ObservationId kDropped = ~ObservationId{0};
    new_ids_.assign(values_.size(), kDropped);
    spare_.clear();
    for (std::size_t i = 0; i < old_ids.size(); ++i) {
      new_ids_[old_ids[i]] = static_cast<ObservationId>(i);
      spare_.push_back(std::move(values_[old_ids[i]]));
    }
    values_.swap(spare_);
    spare_.clear();
    for (auto it = ids_.begin(); it != ids_.end();) {
      const ObservationId id = new_ids_[it->second];
      if (id == kDropped) {
        ids_.erase(it++);
      } else {
        it->second = id;
        ++it;
      }
    }
  }
  void clear() {
    ids_.clear();
    values_.clear();
  }
  std::size_t MemoryBytes() const {
    return (values_.capacity() + spare_.capacity()) * sizeof(Observation) +
           new_ids_.capacity() * sizeof(ObservationId) +
           ids_.capacity() * (sizeof(Observation) + sizeof(ObservationId) + 1);
  }

 private:
  // Mapped apart from malloc's heaps once large (page_allocator.h).
  absl::flat_hash_map<Observation, ObservationId, absl::Hash<Observation>,
                      std::equal_to<Observation>,
                      world::PageAllocator<std::pair<const Observation, ObservationId>>>
      ids_;
  world::PageVector<Observation> values_;
  world::PageVector<Observation> spare_;      // Renumber's, kept to reuse its memory
  world::PageVector<ObservationId> new_ids_;  // Renumber's old id -> new id
};

}  // namespace ferret::planner
