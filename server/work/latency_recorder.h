// LatencyRecorder: counts, errors and percentiles of named latencies (per RPC method, planning,
// queue wait), over the server's lifetime for the counts and over the last `window` samples of
// each name for the percentiles. Thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace ferret::server {

struct LatencySummary {
  std::uint64_t count = 0;
  std::uint64_t errors = 0;
  double p50 = 0.0, p90 = 0.0, p99 = 0.0, max = 0.0;  // seconds
};

class LatencyRecorder {
 public:
  explicit LatencyRecorder(std::size_t window = 8192) : window_(window) {}

  void Record(const std::string& name, double seconds, bool error = false);
  LatencySummary Summary(const std::string& name) const;
  std::map<std::string, LatencySummary> All() const;

 private:
  struct Series {
    std::uint64_t count = 0;
    std::uint64_t errors = 0;
    double max = 0.0;
    std::vector<double> ring;
    std::size_t next = 0;
  };
  static LatencySummary Summarize(const Series& s);

  std::size_t window_;
  mutable absl::Mutex mu_;
  std::map<std::string, Series> series_ ABSL_GUARDED_BY(mu_);
};

}  // namespace ferret::server
