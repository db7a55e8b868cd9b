// Little helpers to write and read snapshots as flat bytes: trivially copyable values appended
// in order, read back with bounds checks. For the domain libraries, planner/ and
// perception/ (the server stores the bytes opaquely); the format carries its own magic and
// version where it is used.
#pragma once

#include <cstdint>
#include <cstring>
#include <functional>
#include <string>
#include <string_view>
#include <type_traits>

namespace ferret::world {

class ByteWriter {
 public:
  // Collects everything in memory (Take() returns it).
  ByteWriter() = default;
  // Hands the bytes to `sink` in pieces instead (about kChunk, large arrays and byte strings
  // as they are), so that a large snapshot can be compressed as it is written without a copy
  // of it in memory. Flush() hands over the rest.
  explicit ByteWriter(std::function<void(std::string_view)> sink) : sink_(std::move(sink)) {
    out_.reserve(kChunk + kSlack);
  }

  template <typename T>
  void Put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const char* p = reinterpret_cast<const char*>(&v);
    out_.append(p, sizeof(T));
    if (sink_ && out_.size() >= kChunk) Flush();
  }
  // `n` values as one block (their object representation, padding included).
  template <typename T>
  void PutArray(const T* values, std::size_t n) {
    static_assert(std::is_trivially_copyable_v<T>);
    const std::string_view bytes(reinterpret_cast<const char*>(values), n * sizeof(T));
    if (sink_ && bytes.size() >= kChunk) {
      Flush();
      sink_(bytes);
      return;
    }
    out_.append(bytes);
    if (sink_ && out_.size() >= kChunk) Flush();
  }
  void Flush() {
    if (sink_ && !out_.empty()) {
      sink_(out_);
      out_.clear();
    }
  }
  void PutBytes(std::string_view bytes) {
    Put<std::uint64_t>(bytes.size());
    if (sink_ && bytes.size() >= kChunk) {
      Flush();
      sink_(bytes);
      return;
    }
    out_.append(bytes.data(), bytes.size());
    if (sink_ && out_.size() >= kChunk) Flush();
  }
  // Room for `bytes` more, so that a large snapshot is written without regrowing (no-op with
  // a sink).
  void Reserve(std::size_t bytes) {
    if (!sink_) out_.reserve(out_.size() + bytes);
  }
  std::string Take() { return std::move(out_); }

 private:
  // With a sink the buffer is reserved once and stays below glibc's smallest mmap threshold
  // (128 KiB): a buffer above it is mapped, and freeing it raises malloc's thresholds for the
  // whole process (then the free tops of its heaps are no longer given back).
  static constexpr std::size_t kChunk = std::size_t{64} << 10;
  static constexpr std::size_t kSlack = std::size_t{4} << 10;  // a Put past kChunk
  std::function<void(std::string_view)> sink_;
  std::string out_;
};

class ByteReader {
 public:
  explicit ByteReader(std::string_view in) : in_(in) {}
  // False (and `v` untouched) when fewer than sizeof(T) bytes are left.
  template <typename T>
  bool Get(T* v) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (in_.size() - pos_ < sizeof(T)) return false;
    std::memcpy(v, in_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  // `n` values written by PutArray; false (nothing read) when fewer bytes are left.
  template <typename T>
  bool GetArray(T* values, std::size_t n) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (n > (in_.size() - pos_) / sizeof(T)) return false;
    if (n == 0) return true;  // `values` may be null then (an empty vector's data())
    std::memcpy(static_cast<void*>(values), in_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
    return true;
  }
  // A count that must fit in what is left at `min_bytes_each` bytes per item.
  bool GetCount(std::uint64_t* n, std::size_t min_bytes_each) {
    if (!Get(n)) return false;
    return min_bytes_each == 0 || *n <= (in_.size() - pos_) / min_bytes_each;
  }
  bool done() const { return pos_ == in_.size(); }

 private:
  std::string_view in_;
  std::size_t pos_ = 0;
};

}  // namespace ferret::world
