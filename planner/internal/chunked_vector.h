// ChunkedVector: an append-only array stored in fixed-size chunks (about 256 KiB each), for the
// planner's large per-simulation records. Appending never moves what is stored: a std::vector
// that doubles copies everything at once, and in a search that copy lands inside one
// simulation (a 30 MB history list took 12 ms to grow, overrunning a 50 ms planning deadline by
// that much). Elements are addressed by index like a vector; references stay valid until
// clear() or destruction. truncate() keeps the chunks, as a vector keeps its capacity.
//
// T must be trivially copyable and trivially destructible (the records are plain data, and
// snapshots copy them as bytes chunk by chunk: ForEachBlock()).
//
// Thread-safety: none (one owner, as a std::vector).
#pragma once

#include <algorithm>
#include <cstddef>
#include <memory>
#include <type_traits>
#include <utility>
#include <vector>

#include "world/page_allocator.h"

namespace ferret::planner::internal {

template <typename T>
class ChunkedVector {
  static_assert(std::is_trivially_copyable_v<T> && std::is_trivially_destructible_v<T>);

 public:
  // Elements per chunk: a power of two near 256 KiB of them (at least one).
  static constexpr std::size_t kChunkShift = [] {
    std::size_t shift = 0;
    while ((std::size_t{2} << shift) * sizeof(T) <= (std::size_t{256} << 10)) ++shift;
    return shift;
  }();
  static constexpr std::size_t kChunkSize = std::size_t{1} << kChunkShift;

  ChunkedVector() = default;
  ChunkedVector(ChunkedVector&& other) noexcept
      : chunks_(std::exchange(other.chunks_, {})), size_(std::exchange(other.size_, 0)) {}
  ChunkedVector& operator=(ChunkedVector&& other) noexcept {
    if (this != &other) {
      Release();
      chunks_ = std::exchange(other.chunks_, {});
      size_ = std::exchange(other.size_, 0);
    }
    return *this;
  }
  ChunkedVector(const ChunkedVector&) = delete;
  ChunkedVector& operator=(const ChunkedVector&) = delete;
  ~ChunkedVector() { Release(); }

  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  // Bytes held, allocated chunks included.
  std::size_t CapacityBytes() const { return chunks_.size() * kChunkSize * sizeof(T); }

  T& operator[](std::size_t i) { return chunks_[i >> kChunkShift][i & (kChunkSize - 1)]; }
  const T& operator[](std::size_t i) const {
    return chunks_[i >> kChunkShift][i & (kChunkSize - 1)];
  }
  T& back() { return (*this)[size_ - 1]; }
  const T& back() const { return (*this)[size_ - 1]; }

  T& push_back(const T& value) {
    if ((size_ >> kChunkShift) == chunks_.size()) {
      chunks_.push_back(world::PageAllocator<T>().allocate(kChunkSize));
    }
    T* slot = &(*this)[size_];
    ++size_;
    return *std::construct_at(slot, value);
  }
  T& emplace_back() { return push_back(T{}); }

  // Keeps the first `n` elements (n <= size()) and the chunks, to be filled again.
  void truncate(std::size_t n) { size_ = std::min(n, size_); }

  // Empties the array and frees its chunks.
  void clear() {
    Release();
    chunks_.clear();
    size_ = 0;
  }

  // Calls fn(const T* data, std::size_t n) for each run of consecutive elements, in order.
  template <typename Fn>
  void ForEachBlock(Fn&& fn) const {
    for (std::size_t c = 0; c * kChunkSize < size_; ++c) {
      fn(static_cast<const T*>(chunks_[c]), std::min(kChunkSize, size_ - c * kChunkSize));
    }
  }

 private:
  void Release() {
    for (T* chunk : chunks_) world::PageAllocator<T>().deallocate(chunk, kChunkSize);
  }

  std::vector<T*> chunks_;
  std::size_t size_ = 0;
};

}  // namespace ferret::planner::internal
