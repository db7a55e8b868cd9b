#include "planner/internal/chunked_vector.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace ferret::planner::internal {
namespace {

struct Record {
  std::uint64_t id = 0;
  double value = 0.0;
};

TEST(ChunkedVectorTest, KeepsOrderAndAddressesAcrossChunks) {
  ChunkedVector<Record> v;
  const std::size_t n = 3 * ChunkedVector<Record>::kChunkSize + 17;
  const Record* first = nullptr;
  for (std::size_t i = 0; i < n; ++i) {
    Record& r = v.push_back({i, 0.5 * static_cast<double>(i)});
    if (i == 0) first = &r;
  }
  ASSERT_EQ(v.size(), n);
  // Growing never moved the first element (a std::vector would have, several times).
  EXPECT_EQ(&v[0], first);
  for (std::size_t i = 0; i < n; ++i) {
    ASSERT_EQ(v[i].id, i) << i;
  }
  EXPECT_EQ(v.back().id, n - 1);
  EXPECT_GE(v.CapacityBytes(), n * sizeof(Record));
}

TEST(ChunkedVectorTest, BlocksCoverEveryElementOnceInOrder) {
  ChunkedVector<Record> v;
  const std::size_t n = 2 * ChunkedVector<Record>::kChunkSize + 5;
  for (std::size_t i = 0; i < n; ++i) v.push_back({i, 0.0});
  std::vector<std::uint64_t> seen;
  std::size_t blocks = 0;
  v.ForEachBlock([&](const Record* p, std::size_t k) {
    ++blocks;
    for (std::size_t i = 0; i < k; ++i) seen.push_back(p[i].id);
  });
  EXPECT_EQ(blocks, 3u);
  ASSERT_EQ(seen.size(), n);
  for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(seen[i], i);
  ChunkedVector<Record> empty;
  empty.ForEachBlock([&](const Record*, std::size_t) { ADD_FAILURE() << "no block expected"; });
}

TEST(ChunkedVectorTest, MoveHandsOverAndClearEmpties) {
  ChunkedVector<Record> a;
  for (std::uint64_t i = 0; i < 10; ++i) a.push_back({i, 0.0});
  ChunkedVector<Record> b(std::move(a));
  EXPECT_EQ(b.size(), 10u);
  EXPECT_EQ(a.size(), 0u);  // NOLINT(bugprone-use-after-move): the moved-from state is defined
  a.push_back({42, 0.0});
  EXPECT_EQ(a[0].id, 42u);
  b = std::move(a);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].id, 42u);
  b.clear();
  EXPECT_TRUE(b.empty());
  EXPECT_EQ(b.CapacityBytes(), 0u);
  b.emplace_back().id = 7;
  EXPECT_EQ(b[0].id, 7u);
}

}  // namespace
}  // namespace ferret::planner::internal
