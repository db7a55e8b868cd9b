// Snapshot bytes as stored: a domain session's snapshot holds the recorded simulation
// histories from which the tree is rebuilt exactly, megabytes of highly repetitive states
// (15 MB after five 0.1 s steps on an 8-object scene), so the store keeps them
// zstd-compressed (about 30x smaller, a few milliseconds per step).
#pragma once

#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace ferret::server {

// zstd level 1, behind a 4-byte tag ("FZ1\0") so that other encodings can follow.
std::string CompressSnapshot(std::string_view snapshot);
// DATA_LOSS for bytes that are not a compressed snapshot or are damaged.
absl::StatusOr<std::string> DecompressSnapshot(std::string_view stored);

}  // namespace ferret::server
