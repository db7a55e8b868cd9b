#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <vector>

#include "planner/internal/particle_slots.h"
#include "world/page_allocator.h"

namespace ferret::planner::internal {
namespace {

// Resident bytes of this process (/proc/self/statm, second field, in pages).
std::uint64_t ResidentBytes() {
  std::ifstream statm("/proc/self/statm");
  std::uint64_t size = 0, resident = 0;
  statm >> size >> resident;
  return resident * static_cast<std::uint64_t>(sysconf(_SC_PAGESIZE));
}

// Blocks of a megabyte with small allocations made between them, as a search's are among a
// server's: from malloc's heaps (glibc serves a megabyte there once a larger mapped block was
// freed) the freed blocks would stay resident around the small ones still alive.
TEST(PageAllocatorTest, LargeBlocksGoBackToTheSystemWhenFreed) {
  {
    // A mapped block freed raises glibc's mmap threshold past 1 MB (volatile: the pair must
    // not be optimized away).
    void* volatile big = std::malloc(std::size_t{4} << 20);
    std::free(big);
  }
  constexpr std::size_t kBlock = std::size_t{1} << 20;
  constexpr int kBlocks = 64;
  std::vector<std::unique_ptr<char[]>> live;
  const std::uint64_t before = ResidentBytes();
  {
    std::vector<world::PageVector<char>> blocks;
    for (int i = 0; i < kBlocks; ++i) {
      blocks.emplace_back(kBlock, 1);  // touched, so resident
      live.push_back(std::make_unique<char[]>(48));
    }
    EXPECT_GE(ResidentBytes(), before + kBlocks * kBlock * 9 / 10);
  }
  EXPECT_LT(ResidentBytes(), before + kBlocks * kBlock / 10);
  EXPECT_EQ(live.size(), std::size_t{kBlocks});
}

TEST(ParticleSlotsTest, KeepsEachSlotsStatesInOrderUpToTheCap) {
  ParticleSlots<int> slots;
  const std::int32_t a = slots.NewSlot();
  const std::int32_t b = slots.NewSlot();
  for (int i = 0; i < 10; ++i) {
    slots.Add(a, i, 4);
    slots.Add(b, 100 + i, 16);
  }
  std::vector<int> in_a, in_b;
  slots.ForEach(a, [&](int s) { in_a.push_back(s); });
  slots.ForEach(b, [&](int s) { in_b.push_back(s); });
  EXPECT_EQ(in_a, (std::vector<int>{0, 1, 2, 3}));
  ASSERT_EQ(in_b.size(), 10u);
  EXPECT_EQ(in_b.front(), 100);
  EXPECT_EQ(in_b.back(), 109);
  EXPECT_EQ(slots.size(a), 4u);

  // Cleared, the slots start again from nothing (their memory kept for the next search).
  slots.clear();
  EXPECT_EQ(slots.num_slots(), 0u);
  const std::int32_t c = slots.NewSlot();
  slots.Add(c, 7, 4);
  std::vector<int> in_c;
  slots.ForEach(c, [&](int s) { in_c.push_back(s); });
  EXPECT_EQ(in_c, std::vector<int>{7});
}

}  // namespace
}  // namespace ferret::planner::internal
