// Little helpers to write and read snapshots as flat bytes: trivially copyable values appended
// in order, read back with bounds checks. Internal to planner/ (the server stores the bytes
// opaquely); the format carries its own magic and version where it is used.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>

namespace ferret::planner::internal {

class ByteWriter {
 public:
  template <typename T>
  void Put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const char* p = reinterpret_cast<const char*>(&v);
    out_.append(p, sizeof(T));
  }
  void PutBytes(std::string_view bytes) {
    Put<std::uint64_t>(bytes.size());
    out_.append(bytes.data(), bytes.size());
  }
  // Room for `bytes` more, so that a large snapshot is written without regrowing.
  void Reserve(std::size_t bytes) { out_.reserve(out_.size() + bytes); }
  std::string Take() { return std::move(out_); }

 private:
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

}  // namespace ferret::planner::internal
