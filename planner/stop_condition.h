// StopCondition: when a search must stop, as a value (after OMPL's
// PlannerTerminationCondition). It combines a wall-clock deadline, a simulation budget and a
// cancellation flag; the search loop is `while (!stop.ShouldStop(simulations))`.
//
// The clock is injectable so that tests can end a search by advancing time rather than by
// sleeping. Thread-safety: ShouldStop may be called concurrently by several search threads;
// the clock passed in must be safe for that (SteadyClock is). A commitment (SetCommitment) is
// for one search thread: copies share it, and its callback runs on the thread that calls
// ShouldStop.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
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

  // A search whose outcome a caller wants to make durable before it ends: `lead` seconds
  // before the deadline (at the first check without a deadline), ShouldStop calls
  // `commit({simulations so far, seconds left, max_simulations(), recent rate})` once. When
  // it returns a total, that many simulations (but no more than max_simulations()) become the
  // whole budget: from then on the deadline no longer stops the search, so that a search
  // given the same belief and that simulation count ends the same way, while the caller
  // stores the count. nullopt declines: the condition goes on as if it had none. The cancel
  // flag still ends a committed search at its next check: the caller then records the count
  // that ran instead.
  struct CommitPoint {
    std::uint64_t simulations = 0;
    double seconds_left = 0.0;  // infinite without a deadline
    std::uint64_t max_simulations = kUnlimited;
    // Simulations per second since 3 x lead before the deadline (or since the first check,
    // when the search began later; 0 when the point is that check): the rate the rest will
    // likely run at, as searches slow down while their trees grow.
    double recent_rate = 0.0;
  };
  using Commit = std::function<std::optional<std::uint64_t>(const CommitPoint&)>;
  StopCondition& SetCommitment(double lead_seconds, Commit commit);
  // Drops the commitment (searches with several threads, which cannot share one).
  StopCondition& ClearCommitment() {
    commitment_.reset();
    return *this;
  }
  // The total a commitment fixed, if it did.
  std::optional<std::uint64_t> committed_simulations() const;

  // True when the search must stop after `simulations` simulations; sets *why when given.
  bool ShouldStop(std::uint64_t simulations, Termination* why = nullptr) const;

  // Inside one simulation (rollouts check it every few steps): true when the search must end
  // now, cancelled or past its deadline, so that the simulation in progress is cut short.
  // Never once a count is committed: its simulations must run whole, as they will be re-run
  // (a cancel then ends the search between two of them).
  bool MustAbandon() const;

  bool has_deadline() const { return clock_ != nullptr; }
  std::uint64_t max_simulations() const { return max_simulations_; }
  // Seconds left before the deadline (infinite without one, 0 when passed).
  double SecondsLeft() const;

 private:
  std::uint64_t max_simulations_ = kUnlimited;
  const Clock* clock_ = nullptr;
  Clock::TimePoint deadline_{};
  const std::atomic<bool>* cancel_ = nullptr;
  struct Commitment {
    double lead_seconds = 0.0;
    Commit commit;
    bool asked = false;
    std::optional<std::uint64_t> total;
    bool sampled = false;  // the count 3 x lead before the deadline, for the recent rate
    std::uint64_t sample_simulations = 0;
    Clock::TimePoint sample_time{};
  };
  // Consults the commitment at `now` (a default TimePoint without a deadline); true once a
  // total is fixed.
  bool Committed(std::uint64_t simulations, Clock::TimePoint now) const;
  std::shared_ptr<Commitment> commitment_;  // shared by copies (one search thread)
};

}  // namespace ferret::planner
