#include "server/work/latency_recorder.h"

#include <algorithm>
#include <cmath>

namespace ferret::server {

void LatencyRecorder::Record(const std::string& name, double seconds, bool error) {
  absl::MutexLock lock(&mu_);
  Series& s = series_[name];
  ++s.count;
  if (error) ++s.errors;
  s.max = std::max(s.max, seconds);
  if (s.ring.size() < window_) {
    s.ring.push_back(seconds);
  } else {
    s.ring[s.next] = seconds;
    s.next = (s.next + 1) % window_;
  }
}

LatencySummary LatencyRecorder::Summarize(const Series& s) {
  LatencySummary out;
  out.count = s.count;
  out.errors = s.errors;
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

}  // namespace ferret::server
