// PageAllocator<T>: a std allocator for bulk storage (the planner's tree nodes, hash tables
// and chunks of recorded histories, the server's snapshot bytes). A block of at least
// kMinMappedBytes is mapped from the system on its own (mmap) and unmapped when freed;
// smaller ones come from operator new.
//
// Why: a search's memory is large and short-lived, the server's other allocations small and
// long-lived. In malloc's heaps the two interleave, and once a session's trees are freed the
// few small allocations left among them keep whole regions resident (measured in ferretd: 64
// sessions closed, 10 MB in use, 30 MB more RSS than at start). Mapped blocks go back to the
// system when freed, whatever else is alive, and sizing them so is local to these containers
// (no process-wide malloc option). Large blocks freed through malloc do harm beyond their
// own: glibc then raises its mmap threshold (up to 32 MB, serving such blocks from the heaps
// again) and its trim threshold to twice that, and the free tops of its thread heaps, which
// malloc_trim does not touch, stay resident up to that size.
//
// Thread-safety: stateless; allocations from any thread.
#pragma once

#include <sys/mman.h>

#include <cstddef>
#include <new>
#include <string>
#include <vector>

namespace ferret::world {

inline constexpr std::size_t kMinMappedBytes = std::size_t{64} << 10;

// Raw blocks: `bytes` rounded up to whole pages when mapped. Precondition of FreeBlock: the
// same `bytes` as AllocateBlock's.
inline void* AllocateBlock(std::size_t bytes) {
  if (bytes < kMinMappedBytes) return ::operator new(bytes);
  void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) throw std::bad_alloc();
  return p;
}
inline void FreeBlock(void* p, std::size_t bytes) noexcept {
  if (p == nullptr) return;
  if (bytes < kMinMappedBytes) {
    ::operator delete(p);
    return;
  }
  munmap(p, bytes);
}

template <typename T>
struct PageAllocator {
  using value_type = T;
  static_assert(alignof(T) <= __STDCPP_DEFAULT_NEW_ALIGNMENT__);

  PageAllocator() = default;
  template <typename U>
  PageAllocator(const PageAllocator<U>&) noexcept {}  // NOLINT(google-explicit-constructor)

  T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_array_new_length();
    return static_cast<T*>(AllocateBlock(n * sizeof(T)));
  }
  void deallocate(T* p, std::size_t n) noexcept { FreeBlock(p, n * sizeof(T)); }

  template <typename U>
  bool operator==(const PageAllocator<U>&) const noexcept {
    return true;
  }
};

// std::vector and std::string with that allocator.
template <typename T>
using PageVector = std::vector<T, PageAllocator<T>>;
using PageString = std::basic_string<char, std::char_traits<char>, PageAllocator<char>>;

}  // namespace ferret::world
