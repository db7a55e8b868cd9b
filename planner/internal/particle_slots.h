// ParticleSlots: the states a search keeps at the root's children for the next belief update
// (POMCP's particles per node), up to a cap per slot, in the order added. All slots share one
// chunked array of entries linked per slot: no allocation per slot, and the memory, mapped apart
// from malloc's heaps (page_allocator.h), is kept by clear() for the next search and returned
// when the planner goes. A vector per slot cost one allocation per child and per doubling: in
// ferretd, 64 searching sessions, the largest source of small allocations.
//
// State must be trivially copyable. Thread-safety: none (one owner, as a std::vector).
#pragma once

#include <cstddef>
#include <cstdint>

#include "planner/internal/chunked_vector.h"
#include "world/page_allocator.h"

namespace ferret::planner::internal {

template <typename State>
class ParticleSlots {
 public:
  // A new, empty slot.
  std::int32_t NewSlot() {
    slots_.push_back({});
    return static_cast<std::int32_t>(slots_.size() - 1);
  }
  std::size_t num_slots() const { return slots_.size(); }
  // Bytes held, kept capacity included.
  std::size_t MemoryBytes() const {
    return entries_.CapacityBytes() + slots_.capacity() * sizeof(Slot);
  }

  // Appends `s` to `slot` unless it holds `cap` states already. Precondition: slot < num_slots().
  void Add(std::int32_t slot, const State& s, std::size_t cap) {
    Slot& sl = slots_[static_cast<std::size_t>(slot)];
    if (sl.count >= cap) return;
    const auto index = static_cast<std::uint32_t>(entries_.size());
    entries_.push_back({s, kEnd});
    if (sl.count == 0) {
      sl.first = index;
    } else {
      entries_[sl.last].next = index;
    }
    sl.last = index;
    ++sl.count;
  }

  std::size_t size(std::int32_t slot) const { return slots_[static_cast<std::size_t>(slot)].count; }
  // fn(const State&) for each state of `slot`, in the order added.
  template <typename Fn>
  void ForEach(std::int32_t slot, Fn&& fn) const {
    const Slot& sl = slots_[static_cast<std::size_t>(slot)];
    std::uint32_t i = sl.first;
    for (std::uint32_t k = 0; k < sl.count; ++k) {
      const Entry& e = entries_[i];
      fn(e.state);
      i = e.next;
    }
  }

  // Drops every slot, keeping the memory.
  void clear() {
    slots_.clear();
    entries_.truncate(0);
  }

 private:
  static constexpr std::uint32_t kEnd = ~std::uint32_t{0};
  struct Entry {
    State state;
    std::uint32_t next;
  };
  struct Slot {
    std::uint32_t first = kEnd;
    std::uint32_t last = kEnd;
    std::uint32_t count = 0;
  };

  ChunkedVector<Entry> entries_;
  world::PageVector<Slot> slots_;
};

}  // namespace ferret::planner::internal
