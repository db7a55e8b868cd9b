#include "server/work/malloc_tuning.h"

#include <cstdlib>
#include <cstring>

#include <gtest/gtest.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace ferret::server {
namespace {

#if defined(__GLIBC__)
// What a sensor step's frame leaves when it ends must be there for the next frame: a block of
// a frame's size comes from the heap, and freed it stays there (glibc's own rule maps the first
// one, and gives a heap's free top back once it passes twice the largest block freed).
TEST(MallocTuningTest, OnceFramesArriveAFreedFrameBlockStaysForTheNext) {
  ConfigureMalloc(2);
  KeepFrameSizedBlocks();
  // Once is enough: again changes nothing.
  KeepFrameSizedBlocks();
  constexpr std::size_t kFrame = std::size_t{5} << 20;  // a 640x480 cloud with colour
  const struct mallinfo2 before = mallinfo2();
  void* frames[3];
  for (void*& f : frames) {
    f = std::malloc(kFrame);
    ASSERT_NE(f, nullptr);
    std::memset(f, 1, kFrame);
  }
  EXPECT_EQ(mallinfo2().hblks, before.hblks) << "frame blocks mapped on their own";
  for (void* f : frames) std::free(f);
  // 15 MB freed at once, as a step's end frees its frame's buffers: all of it kept.
  EXPECT_GE(mallinfo2().fordblks, before.fordblks + 3 * kFrame);
}
#endif

}  // namespace
}  // namespace ferret::server
