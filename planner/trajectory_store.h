// TrajectoryStore: the history list H of the GPOMCP appendix (Algorithm 2). For every
// simulation it keeps the start state and, per step, the action, observation, reward, whether
// the step was inside the tree or in the rollout, and optionally the state after the step.
// GPOMCP replays these (Algorithms 3 and 5) when new objects appear, instead of simulating
// again.
//
// Storage is three flat arrays (trajectory headers, steps, states) in chunks of about 256 KiB
// (internal::ChunkedVector): recording a simulation never copies what is stored, so no single
// simulation pays for the store's growth. Memory is accounted in bytes (sizeof-based: a State that
// owns heap memory is undercounted by that memory) and capped: once the budget is reached,
// Begin() refuses new trajectories and budget_reached() says so. Without per-step states, equal
// start states are stored once (most simulations start from one of the root particles).
//
// Thread-safety: none; each search thread owns its store.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <string_view>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "planner/internal/chunked_vector.h"
#include "planner/model.h"
#include "world/page_allocator.h"

namespace ferret::planner {

template <typename State, typename Observation>
class TrajectoryStore {
 public:
  struct Step {
    Observation observation{};
    double reward = 0.0;
    Action action = kNoAction;
    bool in_tree = false;  // false: the rollout part
    bool terminal = false;
    bool approximate = false;  // a replayed step the reuse approximation changed (GPOMCP)
    // What would be padding, named so that a step's bytes (snapshots copy them as blocks) are
    // all set: two equal sessions write equal snapshots.
    std::uint8_t unused = 0;
  };
  struct Trajectory {
    std::size_t first_step = 0;
    std::size_t first_state = 0;  // the start state; then one state per step if states are kept
    std::uint32_t num_steps = 0;
    std::uint32_t tree_steps = 0;  // steps [0, tree_steps) were inside the tree
  };

  void Configure(bool record_states, std::size_t budget_bytes) {
    record_states_ = record_states;
    budget_bytes_ = budget_bytes;
  }
  bool records_states() const { return record_states_; }

  // Starts a trajectory at `start`. False (and nothing recorded until the next Begin) when the
  // memory budget is reached.
  bool Begin(const State& start) {
    if (OverBudget()) return false;
    Trajectory& t = trajectories_.emplace_back();
    t.first_step = steps_.size();
    t.first_state = record_states_ ? AppendState(start) : InternState(start);
    open_ = true;
    return true;
  }
  // The same, for a caller that draws its start states from a fixed list (the root
  // particles): `hint` is the start's position in that list. A hint only saves looking the
  // state up by its bytes; a stale one (the list changed) costs that lookup, nothing else.
  bool Begin(const State& start, std::size_t hint) {
    if (record_states_) return Begin(start);
    if (OverBudget()) return false;
    if (hint >= hints_.size()) hints_.resize(hint + 1, kNoHint);
    std::size_t& slot = hints_[hint];
    // NOLINTNEXTLINE(bugprone-suspicious-memory-comparison): equal bytes, as InternState
    if (slot == kNoHint || std::memcmp(&states_[slot], &start, sizeof(State)) != 0) {
      slot = InternState(start);
    }
    return BeginAt(slot);
  }
  // Appends a step to the open trajectory; `after` is the state after the step (ignored unless
  // states are recorded). No-op when no trajectory is open.
  void Add(const Step& step, const State& after) {
    if (!open_) return;
    steps_.push_back(step);
    Trajectory& t = trajectories_.back();
    ++t.num_steps;
    if (step.in_tree) t.tree_steps = t.num_steps;
    if (record_states_) states_.push_back(after);
  }
  void End() { open_ = false; }

  // Keeps only the trajectories whose first step is (action, observation) and not terminal,
  // with that step removed: what remains starts at the new root after a real step
  // (Algorithm 2, line 2). The new start state is the recorded state after the first step, or,
  // without recorded states, `advance(start, first_step)` applied to the old start (a model's
  // ReplayStep); an advance that returns false drops the trajectory. `advance` must depend on
  // the start state and the step's action and observation only (which every kept trajectory
  // shares): it runs once per distinct start state, not once per trajectory.
  template <typename Eq, typename Advance>
  void KeepMatching(Action action, const Observation& observation, Eq equal, Advance advance) {
    // Compacted in place, front to back: every kept trajectory loses its first step (and state),
    // so what is written never overtakes what is still to be read, and the chunks the search
    // already touched are reused rather than allocated (and page-faulted) again.
    constexpr std::size_t kUnset = ~std::size_t{0}, kDropped = kUnset - 1;
    // Without recorded states the kept trajectories start from the advanced states, a new
    // (small) set: per old start state, its index there (kUnset: not advanced yet, kDropped:
    // advance refused it).
    world::PageVector<std::size_t> advanced(record_states_ ? 0 : states_.size(), kUnset);
    // The advanced states go to the buffers the previous call left (their chunks reused).
    internal::ChunkedVector<State> starts = std::move(spare_states_);
    starts.truncate(0);
    StateIndex starts_index = std::move(spare_index_);
    starts_index.reset();
    std::size_t out_trajectory = 0, out_step = 0, out_state = 0;
    for (std::size_t k = 0; k < trajectories_.size(); ++k) {
      const Trajectory t = trajectories_[k];
      if (t.num_steps < 2) continue;
      const Step& first = steps_[t.first_step];
      if (first.action != action || first.terminal || !equal(first.observation, observation)) {
        continue;
      }
      Trajectory kept;
      if (record_states_) {
        kept.first_state = out_state;
        for (std::uint32_t i = 1; i <= t.num_steps; ++i) {
          states_[out_state++] = states_[t.first_state + i];
        }
      } else {
        std::size_t& slot = advanced[t.first_state];
        if (slot == kUnset) {
          State s = states_[t.first_state];
          slot = advance(s, first) ? InternInto(starts, starts_index, s) : kDropped;
        }
        if (slot == kDropped) continue;
        kept.first_state = slot;
      }
      kept.first_step = out_step;
      for (std::uint32_t i = 1; i < t.num_steps; ++i) steps_[out_step++] = steps_[t.first_step + i];
      kept.num_steps = t.num_steps - 1;
      kept.tree_steps = t.tree_steps > 0 ? t.tree_steps - 1 : 0;
      trajectories_[out_trajectory++] = kept;
    }
    trajectories_.truncate(out_trajectory);
    steps_.truncate(out_step);
    if (record_states_) {
      states_.truncate(out_state);
    } else {
      std::swap(states_, starts);
      std::swap(state_index_, starts_index);
      spare_states_ = std::move(starts);
      spare_index_ = std::move(starts_index);
    }
    hints_.clear();
    budget_reached_ = false;
    open_ = false;
  }

  // Drops every trajectory, keeping the memory for the ones recorded next (the store's
  // destruction returns it).
  void Clear() {
    hints_.clear();
    trajectories_.truncate(0);
    steps_.truncate(0);
    states_.truncate(0);
    state_index_.reset();
    budget_reached_ = false;
    open_ = false;
  }

  std::size_t size() const { return trajectories_.size(); }
  const Trajectory& trajectory(std::size_t i) const { return trajectories_[i]; }
  const Step& step(const Trajectory& t, std::uint32_t i) const { return steps_[t.first_step + i]; }
  const State& start_state(const Trajectory& t) const { return states_[t.first_state]; }
  // The state after step i. Precondition: records_states().
  const State& state_after(const Trajectory& t, std::uint32_t i) const {
    return states_[t.first_state + 1 + i];
  }
  std::size_t num_steps() const { return steps_.size(); }
  // Without recorded states, trajectories that start from the same state share one copy (most
  // start from one of a few hundred root particles): the distinct start states, and which one
  // a trajectory starts from.
  std::size_t num_states() const { return states_.size(); }
  const State& state(std::size_t i) const { return states_[i]; }
  std::size_t start_index(const Trajectory& t) const { return t.first_state; }
  // The flat storage, for snapshots that copy it as blocks (ForEachBlock).
  const internal::ChunkedVector<Trajectory>& raw_trajectories() const { return trajectories_; }
  const internal::ChunkedVector<Step>& raw_steps() const { return steps_; }
  const internal::ChunkedVector<State>& raw_states() const { return states_; }
  bool budget_reached() const { return budget_reached_; }
  std::size_t MemoryBytes() const {
    return trajectories_.size() * sizeof(Trajectory) + steps_.size() * sizeof(Step) +
           states_.size() * sizeof(State) + state_index_.size() * 2 * sizeof(std::size_t);
  }

 private:
  static constexpr std::size_t kNoHint = ~std::size_t{0};

  // True, and nothing open, once the memory budget is reached.
  bool OverBudget() {
    if (MemoryBytes() < budget_bytes_) return false;
    budget_reached_ = true;
    open_ = false;
    return true;
  }
  // Begins a trajectory at stored state `state` (without recorded states only).
  bool BeginAt(std::size_t state) {
    if (OverBudget()) return false;
    Trajectory& t = trajectories_.emplace_back();
    t.first_step = steps_.size();
    t.first_state = state;
    open_ = true;
    return true;
  }

  std::size_t AppendState(const State& s) {
    states_.push_back(s);
    return states_.size() - 1;
  }
  // The index of a stored state with the same bytes, else a new one. States are trivially
  // copyable; equal bytes mean equal states (unequal padding only costs a duplicate).
  std::size_t InternState(const State& s) { return InternInto(states_, state_index_, s); }
  // Byte hash -> the stored states with it, without an allocation per entry: the newest state
  // of each hash in a flat map, older ones chained through `previous` (one entry per state of
  // the array it indexes, in its order: every state of that array is added through InternInto).
  struct StateIndex {
    static constexpr std::size_t kNone = ~std::size_t{0};
    absl::flat_hash_map<std::size_t, std::size_t, absl::Hash<std::size_t>,
                        std::equal_to<std::size_t>,
                        world::PageAllocator<std::pair<const std::size_t, std::size_t>>>
        newest;
    internal::ChunkedVector<std::size_t> previous;
    std::size_t size() const { return previous.size(); }
    // Empties it, keeping the chunks.
    void reset() {
      newest.clear();
      previous.truncate(0);
    }
  };
  static std::size_t InternInto(internal::ChunkedVector<State>& states, StateIndex& index,
                                const State& s) {
    const std::string_view bytes(reinterpret_cast<const char*>(&s), sizeof(State));
    const std::size_t h = std::hash<std::string_view>{}(bytes);
    const auto it = index.newest.find(h);
    const std::size_t newest = it == index.newest.end() ? StateIndex::kNone : it->second;
    for (std::size_t i = newest; i != StateIndex::kNone; i = index.previous[i]) {
      // Equal bytes imply equal states; states equal by value but not by bytes (0.0 and -0.0)
      // only cost a duplicate copy.
      // NOLINTNEXTLINE(bugprone-suspicious-memory-comparison)
      if (std::memcmp(&states[i], &s, sizeof(State)) == 0) return i;
    }
    states.push_back(s);
    const std::size_t id = states.size() - 1;
    index.previous.push_back(newest);
    index.newest.insert_or_assign(h, id);
    return id;
  }

  internal::ChunkedVector<Trajectory> trajectories_;
  internal::ChunkedVector<Step> steps_;
  internal::ChunkedVector<State> states_;
  StateIndex state_index_;  // byte hash -> states_ index, without recorded states
  // KeepMatching's buffers for the next start states, kept for their memory.
  internal::ChunkedVector<State> spare_states_;
  StateIndex spare_index_;
  std::vector<std::size_t> hints_;  // Begin(start, hint): hint -> states_ index, or kNoHint
  std::size_t budget_bytes_ = std::size_t{256} << 20;
  bool record_states_ = false;
  bool budget_reached_ = false;
  bool open_ = false;
};

}  // namespace ferret::planner
