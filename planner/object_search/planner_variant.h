// The planners a search session can run, as data: GPOMCP (the appendix) and its ablations.
// Everything that names, parses, lists or configures a planner reads this table (the session,
// the benchmarks' flags, the server's conversion of ferret.v1.PlannerKind, the tools' help).
// Adding a variant is an enumerator and a row here, and a value of ferret.v1.PlannerKind named
// PLANNER_KIND_ + the row's name in capitals (server/convert/session_config_convert.cc maps the
// two by name, and its test checks that every wire value has a row).
//
// Thread-safety: constant data.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace ferret::planner::object_search {

// The row index in kPlannerVariants.
enum class PlannerKind { kGpomcp, kGpomcpUcb1, kPomcpF, kPomcp };

struct PlannerVariant {
  PlannerKind kind;
  std::string_view name;  // as the tools, the JSON results and GPOMCP.md spell it
  // When new objects are detected, extend the recorded histories through the new root with
  // them and rebuild the tree from those (Algorithms 2, 3, 5); otherwise the tree restarts.
  bool replays_on_growth;
  // The guessed target object drawn from the grid world stands for a target not yet detected
  // (ModelOptions::use_guess); without it the model knows only the detected objects.
  bool uses_guess;
  // The UCB term for the belief error of reused histories (PomcpOptions::
  // belief_distance_weight; a negative weight means the exploration constant). Off: weight 0.
  bool belief_distance_term;
  std::string_view description;
};

inline constexpr std::array<PlannerVariant, 4> kPlannerVariants = {{
    {PlannerKind::kGpomcp, "gpomcp", true, true, true,
     "GPOMCP: tree reuse when objects appear, the belief-distance UCB term, the guessed target"},
    {PlannerKind::kGpomcpUcb1, "gpomcp_ucb1", true, true, false,
     "GPOMCP's reuse with plain UCB1 (no belief-distance term): the reuse ablation"},
    {PlannerKind::kPomcpF, "pomcp_f", false, true, false,
     "POMCP with the guessed target; the tree restarts when objects appear"},
    {PlannerKind::kPomcp, "pomcp", false, false, false,
     "plain POMCP over the detected objects: no guessed target, no reuse"},
}};

constexpr const PlannerVariant& Variant(PlannerKind kind) {
  return kPlannerVariants[static_cast<std::size_t>(kind)];
}

// The row of `name`, or null.
const PlannerVariant* FindPlannerVariant(std::string_view name);

// The rows' names in table order (flag checks), and joined by `separator` (help texts, errors).
std::vector<std::string> PlannerVariantNameList();
std::string PlannerVariantNames(std::string_view separator = ", ");

std::string_view ToString(PlannerKind kind);
// One of the rows' names; false (and *out unchanged) otherwise.
bool ParsePlannerKind(std::string_view text, PlannerKind* out);

}  // namespace ferret::planner::object_search
