// What a planning step and a belief update return: values, printable (after Ceres' Summary).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "planner/model.h"
#include "planner/stop_condition.h"

namespace ferret::planner {

struct PlanStats {
  std::uint64_t simulations = 0;       // fresh simulations this step, all threads
  std::uint64_t inherited_visits = 0;  // root visits kept from the previous step's tree
  std::size_t tree_nodes = 0;          // belief + action nodes after planning, all threads
  int max_depth = 0;                   // deepest belief node reached
  double elapsed_seconds = 0.0;
  double simulations_per_second = 0.0;
  double nodes_per_second = 0.0;  // tree nodes added per second
  Termination termination = Termination::kSimulations;
  bool node_budget_reached = false;
  double expected_value = 0.0;  // merged Q of the chosen action
  int threads = 1;
  // Each thread's time in its search loop, summed over threads: with several threads, the
  // rest of threads * elapsed_seconds is time a thread waited (for the slowest one to finish
  // its share of a budget in simulations, or to be started).
  double thread_search_seconds = 0.0;
  std::uint64_t trajectories = 0;  // recorded simulation histories, all threads
  std::size_t trajectory_bytes = 0;
  bool trajectory_budget_reached = false;
  // A rollout was cut short by the end of the search (StopCondition::MustAbandon): the same
  // simulation count run again would not give the same tree.
  bool rollout_cut = false;

  std::string ToString() const;
};

struct ActionValue {
  Action action = kNoAction;
  std::uint64_t visits = 0;  // including prior counts
  double value = 0.0;
};

struct PlanResult {
  Action action = kNoAction;  // kNoAction only when the root has no legal action
  PlanStats stats;
  std::vector<ActionValue> root;  // merged over threads, in the tree's action order
  // Exploration-free values (Pomcp::GreedyRootValues), when PomcpOptions::greedy_values is set.
  std::vector<ActionValue> greedy;
};

struct UpdateStats {
  int from_tree = 0;            // particles of the matching child node(s)
  int from_rejection = 0;       // added by rejection sampling from the previous belief
  int from_reinvigoration = 0;  // added by the model's local transformations
  std::uint64_t rejection_attempts = 0;
  bool depleted = false;  // the matching child had fewer particles than the target count
  std::uint64_t inherited_visits = 0;  // visits of the reused subtree's root, all threads
  int particles = 0;                   // particles of the new belief

  std::string ToString() const;
};

}  // namespace ferret::planner
