#include "server/work/malloc_tuning.h"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>

#include <spdlog/spdlog.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace ferret::server {
namespace {

// Set by ConfigureMalloc when the operator left the thresholds to ferretd; taken by the first
// KeepFrameSizedBlocks.
std::atomic<bool> thresholds_ours{false};

// Whether the operator set `variable`, or `tunable` in GLIBC_TUNABLES.
bool OperatorSet(const char* variable, const char* tunable) {
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  return std::getenv(variable) != nullptr ||
         (tunables != nullptr && std::strstr(tunables, tunable) != nullptr);
}

}  // namespace

void ConfigureMalloc(int planning_slots) {
#if defined(__GLIBC__)
  if (!OperatorSet("MALLOC_ARENA_MAX", "glibc.malloc.arena_max") &&
      mallopt(M_ARENA_MAX, std::max(2, planning_slots)) != 1) {
    spdlog::warn("could not limit malloc arenas; memory per session may be higher");
  }
  // Setting either threshold fixes both (glibc then stops adjusting them).
  thresholds_ours.store(!OperatorSet("MALLOC_MMAP_THRESHOLD_", "glibc.malloc.mmap_threshold") &&
                        !OperatorSet("MALLOC_TRIM_THRESHOLD_", "glibc.malloc.trim_threshold") &&
                        !OperatorSet("MALLOC_TOP_PAD_", "glibc.malloc.top_pad"));
#else
  (void)planning_slots;
#endif
}

void KeepFrameSizedBlocks() {
#if defined(__GLIBC__)
  // Read first: every sensor step calls this, and only the first may write.
  if (!thresholds_ours.load(std::memory_order_relaxed) || !thresholds_ours.exchange(false)) return;
  if (mallopt(M_MMAP_THRESHOLD, 16 << 20) != 1 || mallopt(M_TRIM_THRESHOLD, 32 << 20) != 1) {
    spdlog::warn("could not set malloc's thresholds; sensor frames may cost page faults");
  }
#endif
}

}  // namespace ferret::server
