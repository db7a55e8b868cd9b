// The ferret-bench report over every finished trial of a run (resumed ones included): per scene
// and planner the appendix's table (95 % CI of the discounted reward | steps | success) with the
// server-side timings, and each planner's trial-by-trial difference from a baseline planner.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "client/bench/bench_trials.h"

namespace ferret::client::bench {

struct BenchReport {
  std::string markdown;
  nlohmann::json json = nlohmann::json::array();  // the keys of ferret-searchbench --json
};

// `baseline` empty: no paired table.
BenchReport MakeReport(const BenchRun& run, const std::vector<Job>& jobs,
                       const std::map<std::string, nlohmann::json>& done,
                       const std::string& baseline);

}  // namespace ferret::client::bench
