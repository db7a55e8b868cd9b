#include "server/work/memory_trimmer.h"

#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <utility>

#include <spdlog/spdlog.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace ferret::server {
namespace {

double RssMb() { return static_cast<double>(ResidentBytes()) / (1024.0 * 1024.0); }

}  // namespace

std::uint64_t ResidentBytes() {
  std::ifstream statm("/proc/self/statm");
  std::uint64_t size = 0, resident = 0;
  statm >> size >> resident;
  return resident * static_cast<std::uint64_t>(sysconf(_SC_PAGESIZE));
}

MemoryTrimmer::MemoryTrimmer(std::chrono::milliseconds quiet, std::function<int()> open_sessions)
    : quiet_(quiet), open_sessions_(std::move(open_sessions)), thread_([this] { Loop(); }) {}

MemoryTrimmer::~MemoryTrimmer() {
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
  }
  thread_.join();
}

void MemoryTrimmer::SessionClosed() {
  const int open = open_sessions_ ? open_sessions_() : 0;
  absl::MutexLock lock(&mu_);
  peak_open_ = std::max(peak_open_, open + 1);
  pending_ = true;
  last_close_ = std::chrono::steady_clock::now();
}

void MemoryTrimmer::StepEnded() {
  absl::MutexLock lock(&mu_);
  last_step_ = std::chrono::steady_clock::now();
}

std::uint64_t MemoryTrimmer::trims() const {
  absl::MutexLock lock(&mu_);
  return trims_;
}

std::uint64_t MemoryTrimmer::skipped() const {
  absl::MutexLock lock(&mu_);
  return skipped_;
}

void MemoryTrimmer::Loop() {
  absl::MutexLock lock(&mu_);
  while (true) {
    mu_.Await(absl::Condition(this, &MemoryTrimmer::StoppingOrPending));
    if (stopping_) return;
    // Quiet for `quiet_` since the last close and the last step (later ones move it on).
    const auto due = std::max(last_close_, last_step_) + quiet_;
    const auto now = std::chrono::steady_clock::now();
    if (now < due) {
      mu_.AwaitWithTimeout(absl::Condition(&stopping_), absl::FromChrono(due - now));
      continue;
    }
    pending_ = false;
    if (open_sessions_) {
      mu_.Unlock();
      const int open = open_sessions_();
      mu_.Lock();
      if (2 * open > peak_open_) {
        ++skipped_;  // their memory is in use again, or soon will be
        continue;
      }
      peak_open_ = open;
    }
    mu_.Unlock();
#if defined(__GLIBC__)
    const bool report = spdlog::should_log(spdlog::level::debug);
    const double before = report ? RssMb() : 0.0;
    const auto start = std::chrono::steady_clock::now();
    malloc_trim(0);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (report) {
      // In use by the program (live allocations), against what the process holds; mallinfo2
      // walks every arena, so only when it is logged.
      const double in_use = static_cast<double>(mallinfo2().uordblks) / (1024.0 * 1024.0);
      spdlog::debug(
          "memory trimmed after sessions closed in {:.1f} ms: RSS {:.0f} -> {:.0f} MB, {:.0f} MB "
          "in use",
          ms, before, RssMb(), in_use);
    }
#endif
    mu_.Lock();
    ++trims_;
  }
}

}  // namespace ferret::server
