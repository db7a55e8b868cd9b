#include "world/byte_codec.h"

#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace ferret::world {
namespace {

TEST(ByteCodecTest, ArraysRoundTrip) {
  ByteWriter w;
  const std::vector<std::uint32_t> values = {1, 2, 3};
  w.PutArray(values.data(), values.size());
  const std::string bytes = w.Take();
  ByteReader r(bytes);
  std::vector<std::uint32_t> back(3);
  ASSERT_TRUE(r.GetArray(back.data(), back.size()));
  EXPECT_EQ(back, values);
  EXPECT_TRUE(r.done());
  EXPECT_FALSE(r.GetArray(back.data(), 1));  // nothing left
}

// An empty array is read into an empty vector, whose data() may be null (a fuzz finding: a
// null pointer passed to memcpy, undefined even for 0 bytes; UBSan builds catch it).
TEST(ByteCodecTest, AnEmptyArrayIsReadIntoANullPointer) {
  ByteReader r(std::string_view{});
  std::vector<double> empty;
  EXPECT_TRUE(r.GetArray(empty.data(), 0));
  EXPECT_TRUE(r.done());
}

}  // namespace
}  // namespace ferret::world
