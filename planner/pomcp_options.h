// Options of the POMCP engine (Silver & Veness 2010) and its ferret extensions. Every field has
// a default; Validate() names the field, the value and the rule of the first violation.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "absl/status/status.h"

namespace ferret::planner {

// POMCP's domain knowledge levels: which actions the tree tries and how rollouts choose.
enum class Knowledge {
  kLegal,      // legal actions, uniform random rollouts
  kPreferred,  // legal actions with a prior on the model's preferred ones; rollouts sample
               // the preferred actions (falling back to legal ones)
};
std::string_view ToString(Knowledge k);
// "legal" or "preferred"; false for anything else.
bool ParseKnowledge(std::string_view text, Knowledge* out);

struct PomcpOptions {
  // UCB1 exploration constant C_N. Negative: the model's reward range (max - min), as POMCP.
  double exploration = -1.0;
  // GPOMCP's belief-distance weight C_b (appendix Algorithm 4, line 8): the score of an
  // action gains C_b * delta(b,a), delta being the share of its visits that came from
  // replayed histories the reuse approximation would have changed. 0 = plain UCB1.
  // Negative: the exploration constant's value.
  double belief_distance_weight = 0.0;
  // Tree plus rollout depth limit, counted from the root.
  int max_depth = 100;
  // Algorithm 6 (appendix): a rollout stops when gamma^j < rollout_min_discount ...
  double rollout_min_discount = 0.0;
  // ... or when j > rollout_max_depth (j counted from the root).
  int rollout_max_depth = 100;
  // A node is added to the tree once its parent action has this many visits (POMCP: 1).
  int expand_count = 1;

  // Particles of the root belief after an update (POMCP's NumStartStates).
  int particles = 1000;
  // Particles kept per child of the root for the next belief update (Update reads those of the
  // child the real step reached). 0 keeps none: for callers that update the belief themselves
  // (AdvanceTree, then SetBelief), to whom they are only memory; Update then has rejection
  // sampling and the model's reinvigoration alone.
  int max_particles_per_node = 1000;
  // Rejection-sampling attempts per missing particle when the matching child has fewer than
  // `particles` particles. 0 disables rejection sampling.
  int rejection_attempts_per_particle = 20;

  Knowledge tree_knowledge = Knowledge::kLegal;
  Knowledge rollout_knowledge = Knowledge::kLegal;
  // Prior of preferred actions in the tree (POMCP's SmartTreeCount / SmartTreeValue).
  int smart_tree_count = 10;
  double smart_tree_value = 1.0;

  // Memory cap: the tree stops growing at this many nodes (belief plus action nodes) and the
  // result reports it. Split evenly over the search threads.
  std::size_t node_budget = 4'000'000;
  // Keep the subtree of the executed (action, observation) for the next step.
  bool reuse_tree = true;
  // Search threads (root parallelisation: one tree each, root statistics merged).
  int threads = 1;

  // Record each simulation's trajectory (the history list H of the GPOMCP appendix).
  bool record_trajectories = false;
  // Also record the state after every step (needed to extend histories with new objects).
  bool record_states = false;
  // Record each rollout as one step carrying its discounted return (terminal), instead of
  // every rollout step: replay (Algorithm 5) only needs the return, bit for bit the same, and
  // histories shrink about tenfold. Off keeps the full rollout for inspection.
  bool compact_rollouts = false;
  // Memory cap of the recorded trajectories, per search thread; recording stops when reached.
  // 32 MiB: a search of 5,000 simulations per step never reaches it on the scene suite, and at
  // 1 s per step (~250k simulations) gpomcp's rewards with it equal those with 256 MiB within
  // their intervals (ferret-searchbench --history-budget-mb), for an eighth of the memory.
  std::size_t trajectory_budget_bytes = std::size_t{32} << 20;

  // Also report exploration-free root values (PlanResult::greedy) from belief nodes with at
  // least greedy_min_visits visits; one extra pass over the tree per step.
  bool greedy_values = false;
  int greedy_min_visits = 100;

  absl::Status Validate() const;
};

}  // namespace ferret::planner
