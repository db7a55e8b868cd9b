#include "server/work/commit_lead.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace ferret::server {

absl::Status CommitLeadOptions::Validate() const {
  if (!(floor_seconds > 0.0 && std::isfinite(floor_seconds))) {
    return absl::InvalidArgumentError(
        fmt::format("commit lead floor = {}, must be > 0 and finite", floor_seconds));
  }
  if (!(margin_seconds >= 0.0 && std::isfinite(margin_seconds))) {
    return absl::InvalidArgumentError(
        fmt::format("commit lead margin = {}, must be >= 0 and finite", margin_seconds));
  }
  if (!(quantile > 0.0 && quantile <= 1.0)) {
    return absl::InvalidArgumentError(
        fmt::format("commit lead quantile = {}, must be in (0, 1]", quantile));
  }
  if (!(max_share > 0.0 && max_share < 1.0)) {
    return absl::InvalidArgumentError(
        fmt::format("commit lead max_share = {}, must be in (0, 1)", max_share));
  }
  if (window == 0) return absl::InvalidArgumentError("commit lead window must be >= 1");
  return absl::OkStatus();
}

CommitLead::CommitLead(const CommitLeadOptions& options)
    : options_(options), wanted_(options.floor_seconds) {
  ring_.reserve(options_.window);
}

double CommitLead::Seconds(double planning_seconds) const {
  const double wanted = wanted_.load(std::memory_order_relaxed);
  if (!(planning_seconds < std::numeric_limits<double>::infinity())) return wanted;
  return std::min(wanted, std::max(options_.floor_seconds, options_.max_share * planning_seconds));
}

void CommitLead::Record(double post_to_stored_seconds) {
  if (!std::isfinite(post_to_stored_seconds)) return;
  absl::MutexLock lock(&mu_);
  if (ring_.size() < options_.window) {
    ring_.push_back(post_to_stored_seconds);
  } else {
    ring_[next_] = post_to_stored_seconds;
    next_ = (next_ + 1) % options_.window;
  }
  std::vector<double> sorted = ring_;
  const auto k = static_cast<std::size_t>(
      std::ceil(options_.quantile * static_cast<double>(sorted.size())) - 1.0);
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k), sorted.end());
  wanted_.store(std::max(options_.floor_seconds, sorted[k] + options_.margin_seconds),
                std::memory_order_relaxed);
}

}  // namespace ferret::server
