// The ferret-searchbench report: the appendix's table (95 % CI of the discounted reward | steps
// | success) per scene and planner, each planner's paired difference from a baseline, and a
// summary line per planner across the scenes, as Markdown and as JSON (one object per scene
// and planner, with every trial's reward).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "planner/bench/search_trials.h"

namespace ferret::planner::bench {

struct SearchReport {
  std::string markdown;  // the per-scene tables, then the summary
  // One line per planner across all scenes: the mean of the scenes' mean steps, the success
  // rate over all trials, and the paired difference from the baseline over all paired trials,
  // with how many scenes' own intervals lie above / below zero.
  std::string summary;
  nlohmann::json json = nlohmann::json::array();
  int failures = 0;           // trials that did not run
  std::string failure_lines;  // "ferret-searchbench: trial failed: ..." per failed trial
};

// `baseline`: an index into run.planners, or -1 for no paired table.
SearchReport MakeSearchReport(const SearchRun& run, const SearchTrials& trials, int baseline);

}  // namespace ferret::planner::bench
