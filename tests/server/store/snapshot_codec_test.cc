#include "server/store/snapshot_codec.h"

#include <gtest/gtest.h>

namespace ferret::server {
namespace {

std::string Repetitive(std::size_t n) {
  std::string s(n, '\0');
  std::uint32_t x = 12345;
  for (std::size_t i = 0; i < n; ++i) {
    // Mostly repeating bytes with some noise, like recorded states.
    x = x * 1664525u + 1013904223u;
    s[i] = static_cast<char>((i % 97 < 90) ? (i % 7) : (x >> 24));
  }
  return s;
}

TEST(SnapshotCodecTest, PiecesCompressToTheSameBytesBack) {
  const std::string raw = Repetitive(5'000'000);
  SnapshotCompressor c;
  for (std::size_t i = 0; i < raw.size(); i += 300'001)
    c.Add(std::string_view(raw).substr(i, 300'001));
  const std::string stored = c.Finish();
  EXPECT_LT(stored.size(), raw.size() / 4);
  auto back = DecompressSnapshot(stored);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, raw);
  EXPECT_EQ(*DecompressSnapshot(CompressSnapshot("")), "");
}

TEST(SnapshotCodecTest, DamagedBytesAreDataLoss) {
  const std::string stored = CompressSnapshot(Repetitive(100'000));
  EXPECT_EQ(DecompressSnapshot("plain bytes").status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(DecompressSnapshot(stored.substr(0, stored.size() / 2)).status().code(),
            absl::StatusCode::kDataLoss);
  std::string flipped = stored;
  flipped[flipped.size() / 2] = static_cast<char>(flipped[flipped.size() / 2] ^ 0x5A);
  EXPECT_EQ(DecompressSnapshot(flipped).status().code(), absl::StatusCode::kDataLoss);
}

}  // namespace
}  // namespace ferret::server
