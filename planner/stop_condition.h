// StopCondition: when a search must stop, as a value (after OMPL's
// PlannerTerminationCondition). It combines a wall-clock deadline, a simulation budget and a
// cancellation flag; the search loop is `while (!stop.ShouldStop(simulations))`.
//
// The clock is injectable so that tests can end a search by advancing time rather than by
// sleeping. Thread-safety: ShouldStop may be called concurrently by several search threads;
// the clock passed in must be safe for that (SteadyClock is).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <limits>
#include <string_view>

namespace ferret::planner {

class Clock {
 public:
  using TimePoint = std::chrono::steady_clock::time_point;
  virtual ~Clock() = default;
  virtual TimePoint Now() const = 0;
};

// The process's monotonic clock.
class SteadyClock final : public Clock {
 public:
  TimePoint Now() const override { return std::chrono::steady_clock::now(); }
  static const SteadyClock& Instance();
};

// Why a search stopped.
enum class Termination { kSimulations, kDeadline, kCancelled, kNodeBudget, kNoActions };
std::string_view ToString(Termination t);

class StopCondition {
 public:
  static constexpr std::uint64_t kUnlimited = std::numeric_limits<std::uint64_t>::max();

  // No limit at all: only useful combined with the setters below.
  StopCondition() = default;

  static StopCondition Simulations(std::uint64_t n) {
    StopCondition s;
    s.max_simulations_ = n;
    return s;
  }
  // Stops `seconds` after `clock.Now()` at the time of this call. `clock` is borrowed and must
  // outlive the condition.
  static StopCondition Seconds(double seconds, const Clock& clock = SteadyClock::Instance()) {
    StopCondition s;
    s.SetDeadline(seconds, clock);
    return s;
  }

  StopCondition& SetMaxSimulations(std::uint64_t n) {
    max_simulations_ = n;
    return *this;
  }
  StopCondition& SetDeadline(double seconds, const Clock& clock = SteadyClock::Instance());
  // `flag` is borrowed; the search stops soon after it becomes true.
  StopCondition& SetCancelFlag(const std::atomic<bool>* flag) {
    cancel_ = flag;
    return *this;
  }

  // True when the search must stop after `simulations` simulations; sets *why when given.
  bool ShouldStop(std::uint64_t simulations, Termination* why = nullptr) const;

  bool has_deadline() const { return clock_ != nullptr; }
  std::uint64_t max_simulations() const { return max_simulations_; }
  // Seconds left before the deadline (infinite without one, 0 when passed).
  double SecondsLeft() const;

 private:
  std::uint64_t max_simulations_ = kUnlimited;
  const Clock* clock_ = nullptr;
  Clock::TimePoint deadline_{};
  const std::atomic<bool>* cancel_ = nullptr;
};

}  // namespace ferret::planner
