// The stored form of a session's belief: the domain session's bytes (SearchSession::Snapshot),
// preceded, for sessions that took sensor frames, by the perception state: "FPS1", its length
// (u64, little-endian), its bytes; the whole zstd-compressed (store/snapshot_codec.h).
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "perception/pipeline.h"
#include "planner/object_search/search_session.h"
#include "world/page_allocator.h"

namespace ferret::server {

// The compressed snapshot of `domain` with `perception`'s state first (null: none). With
// `yield`, stops early and returns nullopt as soon as yield() is true (it is asked before each
// 256 KiB piece, under a millisecond of compression apart).
std::optional<world::PageString> EncodeSessionSnapshot(
    const perception::Pipeline* perception, const planner::object_search::SearchSession& domain,
    const std::function<bool()>& yield);

// Splits a decompressed snapshot of session `id` into the perception state (empty when there
// is none) and the domain session's bytes (a view into `bytes`). DATA_LOSS when truncated.
absl::Status SplitSessionSnapshot(const std::string& id, std::string_view bytes,
                                  std::string* perception_state, std::string_view* domain);

}  // namespace ferret::server
