#include "planner/stop_condition.h"

#include <algorithm>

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

bool StopCondition::ShouldStop(std::uint64_t simulations, Termination* why) const {
  Termination t;
  if (cancel_ != nullptr && cancel_->load(std::memory_order_relaxed)) {
    t = Termination::kCancelled;
  } else if (simulations >= max_simulations_) {
    t = Termination::kSimulations;
  } else if (clock_ != nullptr && clock_->Now() >= deadline_) {
    t = Termination::kDeadline;
  } else {
    return false;
  }
  if (why != nullptr) *why = t;
  return true;
}

double StopCondition::SecondsLeft() const {
  if (clock_ == nullptr) return std::numeric_limits<double>::infinity();
  const auto left = std::chrono::duration<double>(deadline_ - clock_->Now()).count();
  return std::max(0.0, left);
}

}  // namespace ferret::planner
