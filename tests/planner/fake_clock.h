// A clock that moves only when told to (optionally by a fixed step at every reading), so that
// tests end searches by time without sleeping.
#pragma once

#include <atomic>
#include <chrono>

#include "planner/stop_condition.h"

namespace ferret::planner {

class FakeClock final : public Clock {
 public:
  // Every Now() advances the clock by `tick_seconds` after reading it.
  explicit FakeClock(double tick_seconds = 0.0)
      : tick_ns_(static_cast<long long>(tick_seconds * 1e9)) {}
  TimePoint Now() const override {
    const long long t = now_ns_.fetch_add(tick_ns_);
    ++reads_;
    return TimePoint(std::chrono::nanoseconds(t));
  }
  void Advance(double seconds) { now_ns_ += static_cast<long long>(seconds * 1e9); }
  long long reads() const { return reads_; }

 private:
  long long tick_ns_;
  mutable std::atomic<long long> now_ns_{1'000'000'000};
  mutable std::atomic<long long> reads_{0};
};

}  // namespace ferret::planner
