#include "planner/stop_condition.h"

#include <algorithm>
#include <utility>

namespace ferret::planner {

const SteadyClock& SteadyClock::Instance() {
  static const SteadyClock clock;
  return clock;
}

std::string_view ToString(Termination t) {
  switch (t) {
    case Termination::kSimulations:
      return "simulations";
    case Termination::kDeadline:
      return "deadline";
    case Termination::kCancelled:
      return "cancelled";
    case Termination::kNodeBudget:
      return "node_budget";
    case Termination::kNoActions:
      return "no_actions";
  }
  return "unknown";
}

StopCondition& StopCondition::SetDeadline(double seconds, const Clock& clock) {
  clock_ = &clock;
  const double s = std::max(0.0, seconds);
  deadline_ = clock.Now() + std::chrono::duration_cast<Clock::TimePoint::duration>(
                                std::chrono::duration<double>(s));
  return *this;
}

StopCondition& StopCondition::SetCommitment(double lead_seconds, Commit commit) {
  commitment_ = std::make_shared<Commitment>();
  commitment_->lead_seconds = std::max(0.0, lead_seconds);
  commitment_->commit = std::move(commit);
  return *this;
}

std::optional<std::uint64_t> StopCondition::committed_simulations() const {
  if (commitment_ == nullptr) return std::nullopt;
  return commitment_->total;
}

bool StopCondition::Committed(std::uint64_t simulations, Clock::TimePoint now) const {
  Commitment& c = *commitment_;
  CommitPoint point;
  point.simulations = simulations;
  point.max_simulations = max_simulations_;
  point.seconds_left = std::numeric_limits<double>::infinity();
  if (clock_ != nullptr) {
    point.seconds_left = std::max(0.0, std::chrono::duration<double>(deadline_ - now).count());
    if (!c.sampled && point.seconds_left <= 3.0 * c.lead_seconds) {
      c.sampled = true;
      c.sample_simulations = simulations;
      c.sample_time = now;
    }
    if (point.seconds_left > c.lead_seconds) return false;
    const double window = std::chrono::duration<double>(now - c.sample_time).count();
    if (window > 0.0) {
      point.recent_rate = static_cast<double>(simulations - c.sample_simulations) / window;
    }
  }
  c.asked = true;
  c.total = c.commit(point);
  if (c.total) c.total = std::min(*c.total, max_simulations_);
  return c.total.has_value();
}

bool StopCondition::ShouldStop(std::uint64_t simulations, Termination* why) const {
  if (cancel_ != nullptr && cancel_->load(std::memory_order_relaxed)) {
    if (why != nullptr) *why = Termination::kCancelled;
    return true;
  }
  if (commitment_ != nullptr && commitment_->total) {
    if (simulations < *commitment_->total) return false;
    if (why != nullptr) *why = Termination::kSimulations;
    return true;
  }
  Termination t;
  if (simulations >= max_simulations_) {
    t = Termination::kSimulations;
  } else {
    const Clock::TimePoint now = clock_ != nullptr ? clock_->Now() : Clock::TimePoint{};
    if (commitment_ != nullptr && !commitment_->asked && Committed(simulations, now)) {
      return ShouldStop(simulations, why);
    }
    if (clock_ == nullptr || now < deadline_) return false;
    t = Termination::kDeadline;
  }
  if (why != nullptr) *why = t;
  return true;
}

bool StopCondition::MustAbandon() const {
  if (commitment_ != nullptr && commitment_->total) return false;
  if (cancel_ != nullptr && cancel_->load(std::memory_order_relaxed)) return true;
  return clock_ != nullptr && clock_->Now() >= deadline_;
}

double StopCondition::SecondsLeft() const {
  if (clock_ == nullptr) return std::numeric_limits<double>::infinity();
  const auto left = std::chrono::duration<double>(deadline_ - clock_->Now()).count();
  return std::max(0.0, left);
}

}  // namespace ferret::planner
