#include "server/store/snapshot_codec.h"

#include <gtest/gtest.h>
#include <malloc.h>

#include <cstdlib>
#include <string>
#include <string_view>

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
  const world::PageString stored = c.Finish();
  EXPECT_LT(stored.size(), raw.size() / 4);
  auto back = DecompressSnapshot(stored);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(std::string_view(*back), raw);
  EXPECT_EQ(*DecompressSnapshot(CompressSnapshot("")), "");
}

TEST(SnapshotCodecTest, DamagedBytesAreDataLoss) {
  const world::PageString stored = CompressSnapshot(Repetitive(100'000));
  EXPECT_EQ(DecompressSnapshot("plain bytes").status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(DecompressSnapshot(stored.substr(0, stored.size() / 2)).status().code(),
            absl::StatusCode::kDataLoss);
  std::string flipped(stored.begin(), stored.end());
  flipped[flipped.size() / 2] = static_cast<char>(flipped[flipped.size() / 2] ^ 0x5A);
  EXPECT_EQ(DecompressSnapshot(flipped).status().code(), absl::StatusCode::kDataLoss);
}

// Whether glibc maps a malloc of half a megabyte on its own: true while its mmap threshold is
// below that (it starts at 128 KiB), false once the free of a larger mapped block has raised it
// (and the trim threshold with it: then the free tops of the server's thread heaps stay
// resident). Asked once: the probe's own free raises the threshold to its size.
bool MallocMapsHalfMegabytes() {
  const std::size_t mapped_before = mallinfo2().hblks;
  void* volatile p = std::malloc(std::size_t{512} << 10);
  const bool mapped = mallinfo2().hblks > mapped_before;
  std::free(p);
  return mapped;
}

// Megabytes of noise: they compress to about their own size.
std::string Noise() {
  std::string noise(std::size_t{6} << 20, '\0');
  std::uint64_t x = 88172645463325252ull;
  for (char& c : noise) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    c = static_cast<char>(x);
  }
  return noise;
}

// `noise` compressed and decompressed twice (megabytes of output and a context's buffers).
void CompressAndDecompress(const std::string& noise) {
  for (int round = 0; round < 2; ++round) {
    SnapshotCompressor c;
    for (std::size_t i = 0; i < noise.size(); i += 100'000) {
      c.Add(std::string_view(noise).substr(i, 100'000));
    }
    const world::PageString stored = c.Finish();
    if (stored.size() < noise.size() / 2) std::exit(2);
    auto back = DecompressSnapshot(stored);
    if (!back.ok() || back->size() != noise.size()) std::exit(3);
  }
}

// A checkpoint's megabytes (compressed as they are written, decompressed on a restore) do not
// change how malloc serves the rest of the server.
TEST(SnapshotCodecTest, MegabytesCompressedAndBackLeaveMallocsThresholdsAlone) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer replaces malloc";
#else
  // In a process of its own (a fresh exec, not a fork of this one): what ran before in this
  // one may have raised the threshold already.
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        const std::string noise = Noise();  // alive until the exit (freeing it would count)
        CompressAndDecompress(noise);
        std::exit(MallocMapsHalfMegabytes() ? 0 : 1);
      },
      ::testing::ExitedWithCode(0), "");
#endif
}

}  // namespace
}  // namespace ferret::server
