// The generative-model contract every planner in ferret runs on (POMCP: Silver & Veness 2010,
// "a black-box simulator"; GPOMCP appendix Algorithms 4 and 6).
//
// A model is a const object: all its methods are const and safe to call from several threads
// at once; randomness comes in through the Rng argument. Planners are templates over the model
// (checked by the GenerativeModel concept), so a simulated step is a direct, inlinable call,
// never a virtual one.
//
// One deliberate difference from STYLE.md's `Step(const State&, Action, Rng&) -> State`: Step
// advances the state in place. A planner simulates millions of steps per second and each
// simulation owns a private copy of its state anyway, so returning a fresh state would only
// add a copy per step. The model itself stays const.
#pragma once

#include <array>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <utility>

#include "world/rng.h"

namespace ferret::planner {

// The engine's random generator, shared with perception and the simulator (world/rng.h).
using world::Rng;

// Actions are small integers in [0, NumActions()); their meaning is the model's.
using Action = std::int32_t;
inline constexpr Action kNoAction = -1;

// A list of actions with a fixed capacity, filled by the model without allocating.
// Capacity 256 covers the object-search model's largest workspaces (moves + 2 per object, checked
// there at compile time).
class ActionList {
 public:
  static constexpr int kCapacity = 256;
  void clear() { size_ = 0; }
  // Precondition: size() < kCapacity, which the models guarantee by what they accept (the
  // object-search model: Workspace's limits and kMaxObjects). Checked in every build: a push
  // past the capacity is a broken invariant and aborts, it never writes past the array.
  void push_back(Action a) {
    if (size_ >= kCapacity) [[unlikely]] {
      Overflow();
    }
    items_[static_cast<std::size_t>(size_++)] = a;
  }
  int size() const { return size_; }
  bool empty() const { return size_ == 0; }
  Action operator[](int i) const { return items_[static_cast<std::size_t>(i)]; }
  const Action* begin() const { return items_.data(); }
  const Action* end() const { return items_.data() + size_; }
  bool contains(Action a) const {
    for (Action b : *this) {
      if (b == a) return true;
    }
    return false;
  }

 private:
  [[noreturn]] static void Overflow() {
    std::fprintf(stderr, "ActionList: more than %d actions (a model accepted too many)\n",
                 kCapacity);
    std::abort();
  }

  std::array<Action, kCapacity> items_;  // not zeroed: filled before read, on hot paths
  int size_ = 0;
};

// What one simulated step returns besides the advanced state.
template <typename Observation>
struct StepOutcome {
  Observation observation{};
  double reward = 0.0;
  bool terminal = false;
};

// The reward range, for the automatic UCB exploration constant (max - min).
struct RewardRange {
  double min = 0.0;
  double max = 0.0;
};

// The contract:
// - State: copyable (copied once per simulation and per stored particle).
// - Observation: equality-comparable and hashable through `absl::Hash` (AbslHashValue) or
//   std::hash; observations of one history step are interned to integer ids by the planner.
// - NumActions(): upper bound of action ids (the tree sizes per-action data with it).
// - Step(state, a, rng): advances `state` by action `a` (which must be legal in it).
// - LegalActions(state, out): the actions the tree may try in `state`'s history. States
//   sharing a history must share their legal actions (the planner asks the first state that
//   reaches a node).
// - PreferredActions(state, out): "smart knowledge" of POMCP; may leave `out` empty.
// - RolloutAction(state, rng, use_preferred): the default policy's action.
// - Discount() in (0, 1], Rewards(): the reward range.
template <typename M>
concept GenerativeModel = requires(const M& m, typename M::State& s, const typename M::State& cs,
                                   Action a, Rng& rng, ActionList& out) {
  typename M::State;
  typename M::Observation;
  requires std::copyable<typename M::State>;
  requires std::equality_comparable<typename M::Observation>;
  { m.NumActions() } -> std::convertible_to<int>;
  { m.Step(s, a, rng) } -> std::same_as<StepOutcome<typename M::Observation>>;
  { m.LegalActions(cs, out) } -> std::same_as<void>;
  { m.PreferredActions(cs, out) } -> std::same_as<void>;
  { m.RolloutAction(cs, rng, true) } -> std::convertible_to<Action>;
  { m.Discount() } -> std::convertible_to<double>;
  { m.Rewards() } -> std::same_as<RewardRange>;
};

// Optional: a model that can sample its initial belief.
template <typename M>
concept HasInitialBelief = requires(const M& m, Rng& rng) {
  { m.SampleInitialState(rng) } -> std::same_as<typename M::State>;
};

// Optional: the legal actions at the root, when they differ from those deeper in the tree
// (the object search may declare its guessed object only inside simulations).
template <typename M>
concept HasRootLegalActions = requires(const M& m, const typename M::State& s, ActionList& out) {
  { m.RootLegalActions(s, out) } -> std::same_as<void>;
};

// Optional, for rebuilding trees from recorded histories (GPOMCP, Algorithms 3 and 5): applies
// action `a` to `state` as Step would, but with `observation` given instead of drawn (the
// observation's consequences on the state, such as log-odds, applied the same way).
template <typename M>
concept HasReplayStep = requires(const M& m, typename M::State& s, Action a,
                                 const typename M::Observation& o) {
  { m.ReplayStep(s, a, o) } -> std::same_as<StepOutcome<typename M::Observation>>;
};

// Optional: POMCP's local transformations ("LocalMove") to reinvigorate a depleted belief.
// Perturbs `state` (a particle consistent with the history up to the last real step) and
// returns true if the result is still consistent with the last real (action, observation).
template <typename M>
concept HasReinvigoration = requires(const M& m, typename M::State& s, Action a,
                                     const typename M::Observation& o, Rng& rng) {
  { m.Reinvigorate(s, a, o, rng) } -> std::same_as<bool>;
};

}  // namespace ferret::planner
