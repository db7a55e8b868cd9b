// RockSample(n, k) (Smith & Simmons 2004) as POMCP 1.0 defines it, so that figures compare with
// the reference planners: an n x n grid, k rocks of unknown value, a rover starting at
// (0, n/2) (the standard layouts for (7,8) and (11,11), seeded random rocks otherwise).
// Actions: 0 north, 1 east, 2 south, 3 west, 4 sample, 5 + i check rock i. Moving east off the
// grid ends the episode with +10; sampling a valuable rock +10, a worthless one -10; moving
// into a wall or sampling where there is nothing -100; checks are free and noisy, with
// efficiency (1 + 2^(-d / 20)) / 2 at distance d. Discount 0.95.
//
// The state carries, besides the truth, what the history says of each rock (checks counted,
// net good-bad count, posterior of being valuable): POMCP's "smart knowledge" reads it to
// prefer actions, and Reinvigorate keeps it consistent. Legal knowledge never reads it.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "planner/model.h"
#include "world/rng.h"

namespace ferret::planner::domains {

class RockSample {
 public:
  static constexpr int kMaxRocks = 16;
  enum : Action { kNorth = 0, kEast = 1, kSouth = 2, kWest = 3, kSample = 4, kFirstCheck = 5 };
  enum Obs : std::uint8_t { kNone = 0, kGood = 1, kBad = 2 };

  struct State {
    std::int8_t x = 0;
    std::int8_t y = 0;
    std::uint16_t valuable = 0;   // bit i: rock i is valuable (hidden)
    std::uint16_t collected = 0;  // bit i: rock i was sampled
    // History-derived knowledge per rock (identical for every particle of one history).
    std::array<std::int8_t, kMaxRocks> count{};      // #good - #bad check results
    std::array<std::uint8_t, kMaxRocks> measured{};  // #checks
    std::array<float, kMaxRocks> prob_valuable{};    // posterior from the checks
  };
  using Observation = std::uint8_t;

  // Precondition: 1 <= size <= 64, 1 <= rocks <= kMaxRocks, rocks <= size * size.
  RockSample(int size, int rocks, std::uint64_t layout_seed = 0);

  int size() const { return size_; }
  int num_rocks() const { return num_rocks_; }
  int NumActions() const { return kFirstCheck + num_rocks_; }
  double Discount() const { return 0.95; }
  RewardRange Rewards() const { return {-10.0, 10.0}; }  // POMCP's reward range of 20

  State SampleInitialState(Rng& rng) const;
  StepOutcome<Observation> Step(State& s, Action a, Rng& rng) const;
  void LegalActions(const State& s, ActionList& out) const;
  void PreferredActions(const State& s, ActionList& out) const;
  Action RolloutAction(const State& s, Rng& rng, bool preferred) const;
  // POMCP's LocalMove: flips one rock and keeps the particle if the last check is still
  // consistent.
  bool Reinvigorate(State& s, Action a, const Observation& o, Rng& rng) const;

  // The rock at (x, y), or -1.
  int RockAt(int x, int y) const { return grid_[static_cast<std::size_t>(y * size_ + x)]; }
  struct Cell {
    int x, y;
  };
  const std::vector<Cell>& rocks() const { return rocks_; }
  Cell start() const { return start_; }

 private:
  // Sensor efficiency of checking `rock` from the rover's cell, from a table made once.
  double Efficiency(const State& s, int rock) const {
    return efficiency_[static_cast<std::size_t>((s.y * size_ + s.x) * num_rocks_ + rock)];
  }

  int size_;
  int num_rocks_;
  std::vector<Cell> rocks_;
  std::vector<int> grid_;
  Cell start_;
  double half_efficiency_distance_ = 20.0;
  std::vector<double> efficiency_;  // [cell * num_rocks + rock]
};

}  // namespace ferret::planner::domains
