// Snapshot bytes as stored: a domain session's snapshot holds the recorded simulation
// histories from which the tree is rebuilt exactly, tens of megabytes of highly repetitive
// states after a 1 s step, so the store keeps them zstd-compressed (about 30x smaller).
// SnapshotCompressor compresses while the snapshot is written, so that the raw snapshot never
// sits in memory as one block (allocating and first touching that block cost more than the
// compression). Its output and zstd's own buffers are mapped pages (world/page_allocator.h),
// not malloc's: a checkpoint's megabytes would otherwise raise malloc's thresholds for the
// whole server.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "world/page_allocator.h"

namespace ferret::server {

// zstd level 1 with a content checksum, behind a 4-byte tag ("FZ1\0") so that other
// encodings can follow.
class SnapshotCompressor {
 public:
  SnapshotCompressor();
  ~SnapshotCompressor();
  SnapshotCompressor(const SnapshotCompressor&) = delete;
  SnapshotCompressor& operator=(const SnapshotCompressor&) = delete;

  void Add(std::string_view piece);
  // The stored form of everything added. The compressor is spent afterwards.
  world::PageString Finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

world::PageString CompressSnapshot(std::string_view snapshot);
// DATA_LOSS for bytes that are not a compressed snapshot or are damaged.
absl::StatusOr<world::PageString> DecompressSnapshot(std::string_view stored);

}  // namespace ferret::server
