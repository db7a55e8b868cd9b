// MappedResource: a std::pmr::memory_resource whose every block is mapped from the system on
// its own (whole multiples of world::kMinMappedBytes) and unmapped when freed. The upstream of
// a std::pmr pool for long-lived small records made while a busy server runs (the session
// registry's listings): in malloc's heaps each such record lands in a page that a session's
// freed memory left, and keeps it resident (430 closed sessions' listings of ~1.6 KB kept the
// server at 1.10 of its start RSS, 1.07-1.08 in the pool); in the pool's own blocks they pack
// together. Pages of a block are resident only once
// touched, so the rounding costs address space, not memory.
//
// Thread-safety: stateless; allocations from any thread (a pool over it is not thread-safe).
#pragma once

#include <cstddef>
#include <memory_resource>
#include <new>

#include "world/page_allocator.h"

namespace ferret::world {

class MappedResource final : public std::pmr::memory_resource {
 public:
  static constexpr std::size_t Rounded(std::size_t bytes) {
    return (bytes + kMinMappedBytes - 1) / kMinMappedBytes * kMinMappedBytes;
  }

 private:
  // Mappings are page-aligned: any alignment up to a page is met.
  void* do_allocate(std::size_t bytes, std::size_t alignment) override {
    if (alignment > 4096) throw std::bad_alloc();
    return AllocateBlock(Rounded(bytes == 0 ? 1 : bytes));
  }
  void do_deallocate(void* p, std::size_t bytes, std::size_t /*alignment*/) override {
    FreeBlock(p, Rounded(bytes == 0 ? 1 : bytes));
  }
  bool do_is_equal(const std::pmr::memory_resource& other) const noexcept override {
    return this == &other;
  }
};

}  // namespace ferret::world
