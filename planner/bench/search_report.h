// The ferret-searchbench report: the appendix's table (95 % CI of the discounted reward | steps
// | success) per scene and planner, and each planner's paired difference from a baseline, as
// Markdown and as JSON (one object per scene and planner, with every trial's reward).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "planner/bench/search_trials.h"

namespace ferret::planner::bench {

struct SearchReport {
  std::string markdown;
  nlohmann::json json = nlohmann::json::array();
  int failures = 0;           // trials that did not run
  std::string failure_lines;  // "ferret-searchbench: trial failed: ..." per failed trial
};

// `baseline`: an index into run.planners, or -1 for no paired table.
SearchReport MakeSearchReport(const SearchRun& run, const SearchTrials& trials, int baseline);

}  // namespace ferret::planner::bench
