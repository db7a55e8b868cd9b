// What ferret-searchbench and ferret-bench report alike, written once so that both keep the
// same format and keys: a cell's outcome figures as JSON, and the paired comparison table and
// JSON object (planner/stats.h computes the figures).
#pragma once

#include <string>
#include <string_view>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "planner/stats.h"

namespace ferret::planner::bench {

// The keys every report row shares: a scene and planner's trials, success rate, and the 95 %
// intervals of the discounted reward and of the steps. Each benchmark adds its own timings.
inline nlohmann::json OutcomeJson(std::string_view scene, std::string_view planner, int trials,
                                  double success_rate, const MeanCi& reward, const MeanCi& steps) {
  return {{"scene", scene},
          {"planner", planner},
          {"trials", trials},
          {"success_rate", success_rate},
          {"mean_discounted_reward", reward.mean},
          {"ci95_discounted_reward", reward.ci95},
          {"mean_steps", steps.mean},
          {"ci95_steps", steps.ci95}};
}

// The Markdown heading and header of the table, against `baseline`.
inline std::string PairedTableHeader(std::string_view baseline) {
  return fmt::format(
      "\npaired with {} (trial i of both met the same world draws, seed + i): difference of the "
      "discounted reward\n\n| scene | planner | difference (95% CI) | trials higher / lower / "
      "equal |\n|---|---|---|---|\n",
      baseline);
}

inline std::string PairedTableRow(std::string_view scene, std::string_view planner,
                                  const PairedDifference& d) {
  return fmt::format("| {} | {} | {:+.1f} +- {:.1f} | {} / {} / {} |\n", scene, planner,
                     d.difference.mean, d.difference.ci95, d.higher, d.lower, d.equal);
}

// The "paired" member of a planner's JSON entry.
inline nlohmann::json PairedJson(std::string_view baseline, const PairedDifference& d) {
  return {{"baseline", baseline},
          {"trials", d.trials},
          {"mean_difference", d.difference.mean},
          {"ci95_difference", d.difference.ci95},
          {"trials_higher", d.higher},
          {"trials_lower", d.lower}};
}

}  // namespace ferret::planner::bench
