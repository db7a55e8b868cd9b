// The trials of one ferret-searchbench run: scenes x planners x trials on the measurement-level
// world, run on a few threads, trial t of every planner with world seed + t.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "planner/object_search/search_session.h"
#include "sim/scene.h"
#include "sim/search_episode.h"

namespace ferret::planner::bench {

struct SearchRun {
  std::vector<sim::Scene> scenes;
  std::vector<object_search::PlannerKind> planners;
  int trials = 20;
  std::uint64_t seed = 1;
  object_search::SessionOptions base;  // the planner is set per trial
  sim::EpisodeBudget budget;
  int jobs = 2;           // trials run at once
  bool trace = false;     // every step on stderr
  bool progress = false;  // every finished trial on stderr
};

struct SearchJob {
  int scene, planner, trial;
};

struct SearchTrials {
  std::vector<SearchJob> work;  // scene-major, then planner, then trial
  std::vector<sim::SearchEpisodeResult> results;
  std::vector<std::string> errors;  // empty where the trial ran
};

SearchTrials RunSearchTrials(const SearchRun& run);

}  // namespace ferret::planner::bench
