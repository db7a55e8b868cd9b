#include "planner/domains/rocksample.h"

#include <cmath>
#include <cstdlib>

namespace ferret::planner::domains {

RockSample::RockSample(int size, int rocks, std::uint64_t layout_seed)
    : size_(size), num_rocks_(rocks), grid_(static_cast<std::size_t>(size * size), -1) {
  if (size < 1 || size > 64 || rocks < 1 || rocks > kMaxRocks || rocks > size * size) {
    std::abort();  // precondition, see the header
  }
  if (size == 7 && rocks == 8) {
    rocks_ = {{2, 0}, {0, 1}, {3, 1}, {6, 3}, {2, 4}, {3, 4}, {5, 5}, {1, 6}};
    start_ = {0, 3};
  } else if (size == 11 && rocks == 11) {
    rocks_ = {{0, 3}, {0, 7}, {1, 8}, {2, 4}, {3, 3}, {3, 8},
              {4, 3}, {5, 8}, {6, 1}, {9, 3}, {9, 9}};
    start_ = {0, 5};
  } else {
    Rng rng(layout_seed);
    while (static_cast<int>(rocks_.size()) < rocks) {
      const Cell c{static_cast<int>(rng.UniformInt(static_cast<std::uint32_t>(size))),
                   static_cast<int>(rng.UniformInt(static_cast<std::uint32_t>(size)))};
      bool taken = false;
      for (const Cell& r : rocks_) taken = taken || (r.x == c.x && r.y == c.y);
      if (!taken) rocks_.push_back(c);
    }
    start_ = {0, size / 2};
  }
  for (int i = 0; i < rocks; ++i) {
    grid_[static_cast<std::size_t>(rocks_[i].y * size_ + rocks_[i].x)] = i;
  }
  efficiency_.resize(static_cast<std::size_t>(size * size * rocks));
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      for (int r = 0; r < rocks; ++r) {
        const double dx = x - rocks_[static_cast<std::size_t>(r)].x;
        const double dy = y - rocks_[static_cast<std::size_t>(r)].y;
        const double d = std::sqrt(dx * dx + dy * dy);
        efficiency_[static_cast<std::size_t>((y * size + x) * rocks + r)] =
            (1.0 + std::exp2(-d / half_efficiency_distance_)) * 0.5;
      }
    }
  }
}

RockSample::State RockSample::SampleInitialState(Rng& rng) const {
  State s;
  s.x = static_cast<std::int8_t>(start_.x);
  s.y = static_cast<std::int8_t>(start_.y);
  for (int i = 0; i < num_rocks_; ++i) {
    if (rng.Bernoulli(0.5)) s.valuable |= static_cast<std::uint16_t>(1u << i);
    s.prob_valuable[static_cast<std::size_t>(i)] = 0.5f;
  }
  return s;
}

StepOutcome<RockSample::Observation> RockSample::Step(State& s, Action a, Rng& rng) const {
  StepOutcome<Observation> out;
  out.observation = kNone;
  switch (a) {
    case kNorth:
      if (s.y + 1 < size_) {
        ++s.y;
      } else {
        out.reward = -100;
      }
      return out;
    case kEast:
      if (s.x + 1 < size_) {
        ++s.x;
      } else {
        out.reward = 10;
        out.terminal = true;
      }
      return out;
    case kSouth:
      if (s.y > 0) {
        --s.y;
      } else {
        out.reward = -100;
      }
      return out;
    case kWest:
      if (s.x > 0) {
        --s.x;
      } else {
        out.reward = -100;
      }
      return out;
    case kSample: {
      const int rock = RockAt(s.x, s.y);
      const auto bit = static_cast<std::uint16_t>(1u << (rock < 0 ? 0 : rock));
      if (rock >= 0 && !(s.collected & bit)) {
        s.collected |= bit;
        out.reward = (s.valuable & bit) ? 10 : -10;
      } else {
        out.reward = -100;
      }
      return out;
    }
    default:
      break;
  }
  const int rock = a - kFirstCheck;
  const auto r = static_cast<std::size_t>(rock);
  const double eff = Efficiency(s, rock);
  const bool valuable = (s.valuable >> rock) & 1u;
  const bool correct = rng.Bernoulli(eff);
  const bool good = correct == valuable;
  out.observation = good ? kGood : kBad;
  ++s.measured[r];
  s.count[r] = static_cast<std::int8_t>(s.count[r] + (good ? 1 : -1));
  // Posterior from the prior 1/2 and this check's likelihood ratio.
  const double p = s.prob_valuable[r];
  const double lv = good ? eff : 1.0 - eff;
  const double lw = good ? 1.0 - eff : eff;
  s.prob_valuable[r] = static_cast<float>(p * lv / (p * lv + (1.0 - p) * lw));
  return out;
}

void RockSample::LegalActions(const State& s, ActionList& out) const {
  if (s.y + 1 < size_) out.push_back(kNorth);
  out.push_back(kEast);
  if (s.y > 0) out.push_back(kSouth);
  if (s.x > 0) out.push_back(kWest);
  const int rock = RockAt(s.x, s.y);
  if (rock >= 0 && !((s.collected >> rock) & 1u)) out.push_back(kSample);
  for (int i = 0; i < num_rocks_; ++i) {
    if (!((s.collected >> i) & 1u)) out.push_back(kFirstCheck + i);
  }
}

void RockSample::PreferredActions(const State& s, ActionList& out) const {
  // POMCP 1.0's rules: sample a rock whose checks say good; head east when every remaining
  // rock looks bad; otherwise move towards interesting rocks and check the uncertain ones.
  const int here = RockAt(s.x, s.y);
  if (here >= 0 && !((s.collected >> here) & 1u) && s.count[static_cast<std::size_t>(here)] > 0) {
    out.push_back(kSample);
    return;
  }
  bool all_bad = true, north = false, south = false, west = false, east = false;
  for (int i = 0; i < num_rocks_; ++i) {
    if ((s.collected >> i) & 1u) continue;
    if (s.count[static_cast<std::size_t>(i)] >= 0) {
      all_bad = false;
      const Cell& c = rocks_[static_cast<std::size_t>(i)];
      north = north || c.y > s.y;
      south = south || c.y < s.y;
      west = west || c.x < s.x;
      east = east || c.x > s.x;
    }
  }
  if (all_bad) {
    out.push_back(kEast);
    return;
  }
  if (s.y + 1 < size_ && north) out.push_back(kNorth);
  if (east) out.push_back(kEast);
  if (s.y > 0 && south) out.push_back(kSouth);
  if (s.x > 0 && west) out.push_back(kWest);
  for (int i = 0; i < num_rocks_; ++i) {
    const auto r = static_cast<std::size_t>(i);
    if (!((s.collected >> i) & 1u) && s.prob_valuable[r] != 0.0f && s.prob_valuable[r] != 1.0f &&
        s.measured[r] < 5 && std::abs(s.count[r]) < 2) {
      out.push_back(kFirstCheck + i);
    }
  }
}

Action RockSample::RolloutAction(const State& s, Rng& rng, bool preferred) const {
  ActionList actions;
  if (preferred) PreferredActions(s, actions);
  if (actions.empty()) LegalActions(s, actions);
  return actions[static_cast<int>(rng.UniformInt(static_cast<std::uint32_t>(actions.size())))];
}

bool RockSample::Reinvigorate(State& s, Action a, const Observation& o, Rng& rng) const {
  const int flip = static_cast<int>(rng.UniformInt(static_cast<std::uint32_t>(num_rocks_)));
  s.valuable ^= static_cast<std::uint16_t>(1u << flip);
  if (a < kFirstCheck) return true;
  // The flipped particle must still explain the last check: draw its observation again.
  const int rock = a - kFirstCheck;
  const bool valuable = (s.valuable >> rock) & 1u;
  const bool good = rng.Bernoulli(Efficiency(s, rock)) == valuable;
  return (good ? kGood : kBad) == o;
}

}  // namespace ferret::planner::domains
