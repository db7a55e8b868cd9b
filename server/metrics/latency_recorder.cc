#include "server/metrics/latency_recorder.h"

#include <algorithm>
#include <cmath>

namespace ferret::server {

LatencyRecorder::Series& LatencyRecorder::AddLocked(const std::string& name, double seconds,
                                                    bool error) {
  Series& s = series_[name];
  LatencyHistogram& h = s.histogram;
  ++h.count;
  if (error) ++h.errors;
  h.sum += seconds;
  const auto bucket = std::lower_bound(kBucketBounds.begin(), kBucketBounds.end(), seconds);
  ++h.buckets[static_cast<std::size_t>(bucket - kBucketBounds.begin())];
  s.max = std::max(s.max, seconds);
  if (s.ring.size() < window_) {
    s.ring.push_back(seconds);
  } else {
    s.ring[s.next] = seconds;
    s.next = (s.next + 1) % window_;
  }
  return s;
}

void LatencyRecorder::Record(const std::string& name, double seconds, bool error) {
  absl::MutexLock lock(&mu_);
  AddLocked(name, seconds, error);
}

void LatencyRecorder::RecordCall(const std::string& name, double seconds, absl::StatusCode code) {
  absl::MutexLock lock(&mu_);
  LatencyHistogram& h = AddLocked(name, seconds, code != absl::StatusCode::kOk).histogram;
  h.rpc = true;
  ++h.codes[code];
}

LatencySummary LatencyRecorder::Summarize(const Series& s) {
  LatencySummary out;
  out.count = s.histogram.count;
  out.errors = s.histogram.errors;
  out.max = s.max;
  if (s.ring.empty()) return out;
  std::vector<double> v = s.ring;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    const auto i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
    return v[std::min(i, v.size() - 1)];
  };
  out.p50 = at(0.50);
  out.p90 = at(0.90);
  out.p99 = at(0.99);
  return out;
}

LatencySummary LatencyRecorder::Summary(const std::string& name) const {
  absl::MutexLock lock(&mu_);
  auto it = series_.find(name);
  return it == series_.end() ? LatencySummary{} : Summarize(it->second);
}

std::map<std::string, LatencySummary> LatencyRecorder::All() const {
  absl::MutexLock lock(&mu_);
  std::map<std::string, LatencySummary> out;
  for (const auto& [name, s] : series_) out[name] = Summarize(s);
  return out;
}

std::map<std::string, LatencyHistogram> LatencyRecorder::Histograms() const {
  absl::MutexLock lock(&mu_);
  std::map<std::string, LatencyHistogram> out;
  for (const auto& [name, s] : series_) out[name] = s.histogram;
  return out;
}

}  // namespace ferret::server
