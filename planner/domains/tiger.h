// Tiger (Kaelbling, Littman & Cassandra 1998), episodic: a tiger is behind the left or the right
// door. Listening costs 1 and hears the tiger's side with probability 0.85; opening the door
// without the tiger gives +10, the tiger's door -100, and opening either door ends the episode
// (so the value is finite and exact value iteration over the listening count is possible: see
// TigerValueIteration). Discount 0.95.
#pragma once

#include <cstdint>

#include "planner/model.h"
#include "world/rng.h"

namespace ferret::planner::domains {

class Tiger {
 public:
  enum : Action { kListen = 0, kOpenLeft = 1, kOpenRight = 2 };
  enum : std::uint8_t { kHearLeft = 0, kHearRight = 1, kNothing = 2 };
  struct State {
    bool tiger_left = false;  // hidden
    // History-derived knowledge: #"left" - #"right" heard so far (the same in every particle
    // of one history; the belief is a function of it). Read only by the preferred actions.
    std::int8_t heard = 0;
  };
  using Observation = std::uint8_t;

  static constexpr double kAccuracy = 0.85;

  int NumActions() const { return 3; }
  double Discount() const { return 0.95; }
  RewardRange Rewards() const { return {-100.0, 10.0}; }
  State SampleInitialState(Rng& rng) const { return {rng.Bernoulli(0.5), 0}; }
  StepOutcome<Observation> Step(State& s, Action a, Rng& rng) const {
    if (a == kListen) {
      const bool correct = rng.Bernoulli(kAccuracy);
      const bool left = s.tiger_left == correct;
      if (s.heard > -100 && s.heard < 100)
        s.heard = static_cast<std::int8_t>(s.heard + (left ? 1 : -1));
      return {left ? kHearLeft : kHearRight, -1.0, false};
    }
    const bool opened_tiger = (a == kOpenLeft) == s.tiger_left;
    return {kNothing, opened_tiger ? -100.0 : 10.0, true};
  }
  // Step with the observation given (for rebuilding trees from recorded histories).
  StepOutcome<Observation> ReplayStep(State& s, Action a, const Observation& o) const {
    if (a == kListen) {
      if (s.heard > -100 && s.heard < 100) {
        s.heard = static_cast<std::int8_t>(s.heard + (o == kHearLeft ? 1 : -1));
      }
      return {o, -1.0, false};
    }
    const bool opened_tiger = (a == kOpenLeft) == s.tiger_left;
    return {kNothing, opened_tiger ? -100.0 : 10.0, true};
  }
  void LegalActions(const State&, ActionList& out) const {
    out.push_back(kListen);
    out.push_back(kOpenLeft);
    out.push_back(kOpenRight);
  }
  // Open the door away from the tiger once the net count says so twice; listen before.
  void PreferredActions(const State& s, ActionList& out) const {
    if (s.heard >= 2) {
      out.push_back(kOpenRight);
    } else if (s.heard <= -2) {
      out.push_back(kOpenLeft);
    } else {
      out.push_back(kListen);
    }
  }
  Action RolloutAction(const State& s, Rng& rng, bool preferred) const {
    if (preferred) {
      ActionList a;
      PreferredActions(s, a);
      return a[0];
    }
    return static_cast<Action>(rng.UniformInt(3));
  }
};

// Exact optimal action values of episodic Tiger after a net count `heard` of "left" minus
// "right" observations (the belief is a function of that count alone; 0 = uniform), by value
// iteration over the count.
struct TigerValues {
  double listen = 0.0;
  double open_left = 0.0;
  double open_right = 0.0;
  Action best() const {
    if (listen >= open_left && listen >= open_right) return Tiger::kListen;
    return open_left > open_right ? Tiger::kOpenLeft : Tiger::kOpenRight;
  }
};
TigerValues TigerValueIteration(int heard = 0, double discount = 0.95, int max_count = 60,
                                int iterations = 2000);

}  // namespace ferret::planner::domains
