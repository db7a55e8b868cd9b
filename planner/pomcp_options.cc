#include "planner/pomcp_options.h"

#include <cmath>

#include <fmt/format.h>

namespace ferret::planner {

std::string_view ToString(Knowledge k) {
  return k == Knowledge::kPreferred ? "preferred" : "legal";
}

bool ParseKnowledge(std::string_view text, Knowledge* out) {
  if (text == "legal") {
    *out = Knowledge::kLegal;
  } else if (text == "preferred") {
    *out = Knowledge::kPreferred;
  } else {
    return false;
  }
  return true;
}

namespace {

template <typename T>
absl::Status Rule(bool ok, std::string_view field, T value, std::string_view rule) {
  if (ok) return absl::OkStatus();
  return absl::InvalidArgumentError(fmt::format("PomcpOptions::{} = {}, {}", field, value, rule));
}

}  // namespace

absl::Status PomcpOptions::Validate() const {
  const absl::Status checks[] = {
      Rule(std::isfinite(exploration), "exploration", exploration,
           "must be finite (negative = from the reward range)"),
      Rule(std::isfinite(belief_distance_weight), "belief_distance_weight", belief_distance_weight,
           "must be finite (negative = the exploration constant)"),
      Rule(max_depth >= 1, "max_depth", max_depth, "must be >= 1"),
      Rule(rollout_min_discount >= 0.0 && rollout_min_discount < 1.0, "rollout_min_discount",
           rollout_min_discount, "must be in [0, 1)"),
      Rule(rollout_max_depth >= 0, "rollout_max_depth", rollout_max_depth, "must be >= 0"),
      Rule(expand_count >= 1, "expand_count", expand_count, "must be >= 1"),
      Rule(particles >= 1, "particles", particles, "must be >= 1"),
      Rule(max_particles_per_node >= 0, "max_particles_per_node", max_particles_per_node,
           "must be >= 0"),
      Rule(rejection_attempts_per_particle >= 0, "rejection_attempts_per_particle",
           rejection_attempts_per_particle, "must be >= 0"),
      Rule(smart_tree_count >= 0, "smart_tree_count", smart_tree_count, "must be >= 0"),
      Rule(std::isfinite(smart_tree_value), "smart_tree_value", smart_tree_value, "must be finite"),
      Rule(node_budget >= 16, "node_budget", node_budget, "must be >= 16"),
      Rule(threads >= 1 && threads <= 256, "threads", threads, "must be in [1, 256]"),
      Rule(node_budget / static_cast<std::size_t>(threads > 0 ? threads : 1) >= 16, "node_budget",
           node_budget, "must leave >= 16 nodes per search thread"),
      Rule(greedy_min_visits >= 1, "greedy_min_visits", greedy_min_visits, "must be >= 1"),
      Rule(!record_states || record_trajectories, "record_states", record_states,
           "needs record_trajectories"),
  };
  for (const absl::Status& s : checks) {
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

}  // namespace ferret::planner
