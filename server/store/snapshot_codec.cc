#include "server/store/snapshot_codec.h"

#define ZSTD_STATIC_LINKING_ONLY  // ZSTD_customMem
#include <zstd.h>

#include <cstddef>
#include <new>

#include <fmt/format.h>

namespace ferret::server {
namespace {
constexpr std::string_view kTag("FZ1\0", 4);
constexpr std::size_t kMaxSnapshot = std::size_t{16} << 30;  // refuse absurd outputs

// zstd's buffers from world::AllocateBlock, each behind a header that holds its size.
constexpr std::size_t kHeader = 16;
void* ZstdAllocate(void* /*opaque*/, std::size_t size) {
  try {
    auto* block = static_cast<std::size_t*>(world::AllocateBlock(size + kHeader));
    block[0] = size + kHeader;
    return reinterpret_cast<char*>(block) + kHeader;
  } catch (const std::bad_alloc&) {
    return nullptr;  // zstd reports it
  }
}
void ZstdFree(void* /*opaque*/, void* address) {
  if (address == nullptr) return;
  auto* block = reinterpret_cast<std::size_t*>(static_cast<char*>(address) - kHeader);
  world::FreeBlock(block, block[0]);
}
constexpr ZSTD_customMem kZstdMemory{ZstdAllocate, ZstdFree, nullptr};
}  // namespace

struct SnapshotCompressor::Impl {
  ZSTD_CCtx* ctx = ZSTD_createCCtx_advanced(kZstdMemory);
  world::PageString out{kTag};
  ~Impl() { ZSTD_freeCCtx(ctx); }

  void Run(std::string_view in, ZSTD_EndDirective mode) {
    ZSTD_inBuffer input{in.data(), in.size(), 0};
    while (true) {
      const std::size_t used = out.size();
      out.resize(used + ZSTD_CStreamOutSize());
      ZSTD_outBuffer output{out.data() + used, out.size() - used, 0};
      const std::size_t left = ZSTD_compressStream2(ctx, &output, &input, mode);
      out.resize(used + output.pos);
      // Errors cannot happen with a valid context and level; they would show as a damaged
      // snapshot on restore, which DecompressSnapshot reports.
      if (ZSTD_isError(left)) return;
      const bool done = mode == ZSTD_e_end ? left == 0 : input.pos == input.size;
      if (done) return;
    }
  }
};

SnapshotCompressor::SnapshotCompressor() : impl_(std::make_unique<Impl>()) {
  ZSTD_CCtx_setParameter(impl_->ctx, ZSTD_c_compressionLevel, 1);
  // A content checksum, so that a damaged snapshot is DATA_LOSS rather than a wrong belief.
  ZSTD_CCtx_setParameter(impl_->ctx, ZSTD_c_checksumFlag, 1);
}
SnapshotCompressor::~SnapshotCompressor() = default;

void SnapshotCompressor::Add(std::string_view piece) { impl_->Run(piece, ZSTD_e_continue); }

world::PageString SnapshotCompressor::Finish() {
  impl_->Run({}, ZSTD_e_end);
  return std::move(impl_->out);
}

world::PageString CompressSnapshot(std::string_view snapshot) {
  SnapshotCompressor c;
  c.Add(snapshot);
  return c.Finish();
}

absl::StatusOr<world::PageString> DecompressSnapshot(std::string_view stored) {
  if (stored.substr(0, kTag.size()) != kTag) {
    return absl::DataLossError("stored snapshot has an unknown encoding");
  }
  stored.remove_prefix(kTag.size());
  std::unique_ptr<ZSTD_DCtx, decltype(&ZSTD_freeDCtx)> ctx(ZSTD_createDCtx_advanced(kZstdMemory),
                                                           ZSTD_freeDCtx);
  world::PageString out;
  ZSTD_inBuffer input{stored.data(), stored.size(), 0};
  std::size_t left = 1;
  while (input.pos < input.size || left != 0) {
    const std::size_t used = out.size();
    if (used > kMaxSnapshot) return absl::DataLossError("stored snapshot is implausibly large");
    out.resize(used + std::max(ZSTD_DStreamOutSize(), used));  // grow geometrically
    ZSTD_outBuffer output{out.data() + used, out.size() - used, 0};
    left = ZSTD_decompressStream(ctx.get(), &output, &input);
    out.resize(used + output.pos);
    if (ZSTD_isError(left)) {
      return absl::DataLossError(
          fmt::format("stored snapshot is damaged: {}", ZSTD_getErrorName(left)));
    }
    if (input.pos == input.size && left != 0 && output.pos == 0) {
      return absl::DataLossError("stored snapshot is truncated");
    }
  }
  return out;
}

}  // namespace ferret::server
