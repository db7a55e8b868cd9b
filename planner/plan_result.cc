#include "planner/plan_result.h"

#include <fmt/format.h>

namespace ferret::planner {

std::string PlanStats::ToString() const {
  return fmt::format(
      "simulations={} inherited={} nodes={} depth={} elapsed={:.4f}s sims/s={:.0f} "
      "nodes/s={:.0f} stop={} node_budget_reached={} value={:.3f} threads={} trajectories={} "
      "trajectory_bytes={}",
      simulations, inherited_visits, tree_nodes, max_depth, elapsed_seconds, simulations_per_second,
      nodes_per_second, planner::ToString(termination), node_budget_reached, expected_value,
      threads, trajectories, trajectory_bytes);
}

std::string UpdateStats::ToString() const {
  return fmt::format(
      "particles={} from_tree={} from_rejection={} from_reinvigoration={} attempts={} "
      "depleted={} inherited={}",
      particles, from_tree, from_rejection, from_reinvigoration, rejection_attempts, depleted,
      inherited_visits);
}

}  // namespace ferret::planner
