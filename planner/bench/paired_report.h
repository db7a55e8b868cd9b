// The paired comparison table and JSON object that ferret-searchbench and ferret-bench print
// (planner/stats.h computes the figures), written once so that both keep the same format and
// keys.
#pragma once

#include <string>
#include <string_view>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "planner/stats.h"

namespace ferret::planner::bench {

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
