#include "server/store/snapshot_codec.h"

#include <zstd.h>

#include <fmt/format.h>

namespace ferret::server {
namespace {
constexpr std::string_view kTag("FZ1\0", 4);
constexpr std::size_t kMaxSnapshot = std::size_t{4} << 30;  // refuse absurd frame sizes
}  // namespace

std::string CompressSnapshot(std::string_view snapshot) {
  std::string out(kTag);
  out.resize(kTag.size() + ZSTD_compressBound(snapshot.size()));
  const std::size_t n = ZSTD_compress(out.data() + kTag.size(), out.size() - kTag.size(),
                                      snapshot.data(), snapshot.size(), 1);
  // Compressing into a buffer of ZSTD_compressBound bytes cannot fail.
  out.resize(kTag.size() + n);
  return out;
}

absl::StatusOr<std::string> DecompressSnapshot(std::string_view stored) {
  if (stored.substr(0, kTag.size()) != kTag) {
    return absl::DataLossError("stored snapshot has an unknown encoding");
  }
  stored.remove_prefix(kTag.size());
  const unsigned long long size = ZSTD_getFrameContentSize(stored.data(), stored.size());
  if (size == ZSTD_CONTENTSIZE_ERROR || size == ZSTD_CONTENTSIZE_UNKNOWN || size > kMaxSnapshot) {
    return absl::DataLossError("stored snapshot is damaged (bad zstd frame header)");
  }
  std::string out(static_cast<std::size_t>(size), '\0');
  const std::size_t n = ZSTD_decompress(out.data(), out.size(), stored.data(), stored.size());
  if (ZSTD_isError(n) || n != out.size()) {
    return absl::DataLossError(fmt::format("stored snapshot is damaged: {}", ZSTD_getErrorName(n)));
  }
  return out;
}

}  // namespace ferret::server
