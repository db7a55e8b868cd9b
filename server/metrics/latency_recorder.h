// LatencyRecorder: counts, errors and percentiles of named latencies (per RPC method, planning,
// queue wait), over the server's lifetime for the counts and over the last `window` samples of
// each name for the percentiles. Every sample is also counted in fixed histogram buckets
// (kBucketBounds) with a running sum, and an RPC's sample with its status code, for the
// Prometheus endpoint (prometheus_collector.h), which reads them with Histograms(). Thread-safe.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"

namespace ferret::server {

struct LatencySummary {
  std::uint64_t count = 0;
  std::uint64_t errors = 0;
  double p50 = 0.0, p90 = 0.0, p99 = 0.0, max = 0.0;  // seconds
};

// Upper bounds (seconds) of the histogram buckets, from a fast store commit (0.5 ms) to a long
// planning budget (60 s); the last bucket (+Inf) is implicit.
inline constexpr std::array<double, 16> kBucketBounds = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                                         0.05,   0.1,   0.25,   0.5,   1.0,  2.5,
                                                         5.0,    10.0,  30.0,   60.0};

// One series since the server started: the samples per bucket (not cumulative: `buckets[i]`
// counts samples in (bound[i-1], bound[i]], the last one those above every bound), their sum,
// and, for an RPC, the calls by status code.
struct LatencyHistogram {
  std::array<std::uint64_t, kBucketBounds.size() + 1> buckets{};
  double sum = 0.0;
  std::uint64_t count = 0;
  std::uint64_t errors = 0;
  bool rpc = false;  // recorded with RecordCall
  std::map<absl::StatusCode, std::uint64_t> codes;
};

class LatencyRecorder {
 public:
  explicit LatencyRecorder(std::size_t window = 8192) : window_(window) {}

  void Record(const std::string& name, double seconds, bool error = false);
  // One call of RPC method `name` that ended with `code` (an error unless OK).
  void RecordCall(const std::string& name, double seconds, absl::StatusCode code);
  LatencySummary Summary(const std::string& name) const;
  std::map<std::string, LatencySummary> All() const;
  std::map<std::string, LatencyHistogram> Histograms() const;

 private:
  struct Series {
    LatencyHistogram histogram;
    double max = 0.0;
    std::vector<double> ring;
    std::size_t next = 0;
  };
  static LatencySummary Summarize(const Series& s);
  Series& AddLocked(const std::string& name, double seconds, bool error)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  std::size_t window_;
  mutable absl::Mutex mu_;
  std::map<std::string, Series> series_ ABSL_GUARDED_BY(mu_);
};

}  // namespace ferret::server
