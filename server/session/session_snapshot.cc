#include "server/session/session_snapshot.h"

#include <cstdint>
#include <cstring>

#include <fmt/format.h>

#include "server/store/snapshot_codec.h"

namespace ferret::server {
namespace {
constexpr std::string_view kPerceptionTag = "FPS1";
}  // namespace

std::optional<world::PageString> EncodeSessionSnapshot(
    const perception::Pipeline* perception, const planner::object_search::SearchSession& domain,
    const std::function<bool()>& yield) {
  SnapshotCompressor compressor;
  bool yielded = false;
  // Large pieces are compressed 256 KiB at a time (under a millisecond each), so that a step
  // that arrives waits little for a yielding checkpoint.
  constexpr std::size_t kSlice = 256 << 10;
  auto add = [&](std::string_view piece) {
    while (!piece.empty() && !yielded) {
      if (yield && yield()) {
        yielded = true;
        return;
      }
      const std::string_view slice = piece.substr(0, kSlice);
      compressor.Add(slice);
      piece.remove_prefix(slice.size());
    }
  };
  if (perception != nullptr) {
    // Its size first (a pass that only counts), then its bytes as they are made: no copy of
    // the fused map in memory.
    std::uint64_t n = 0;
    perception->SaveState([&n](std::string_view piece) { n += piece.size(); });
    add(kPerceptionTag);
    add(std::string_view(reinterpret_cast<const char*>(&n), sizeof(n)));
    perception->SaveState(add);
  }
  domain.Snapshot(add);
  if (yielded) return std::nullopt;
  return compressor.Finish();
}

absl::Status SplitSessionSnapshot(const std::string& id, std::string_view bytes,
                                  std::string* perception_state, std::string_view* domain) {
  perception_state->clear();
  if (bytes.substr(0, kPerceptionTag.size()) == kPerceptionTag) {
    std::uint64_t n = 0;
    if (bytes.size() < kPerceptionTag.size() + sizeof(n)) {
      return absl::DataLossError(fmt::format("session {}: truncated perception state", id));
    }
    std::memcpy(&n, bytes.data() + kPerceptionTag.size(), sizeof(n));
    bytes.remove_prefix(kPerceptionTag.size() + sizeof(n));
    if (n > bytes.size()) {
      return absl::DataLossError(fmt::format("session {}: truncated perception state", id));
    }
    perception_state->assign(bytes.substr(0, n));
    bytes.remove_prefix(n);
  }
  *domain = bytes;
  return absl::OkStatus();
}

}  // namespace ferret::server
