// One object-search episode: a MeasurementWorld and a SearchSession stepping in a loop until a
// declaration or the session's step limit. Used by ferret-searchbench and the tests.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "absl/status/statusor.h"
#include "planner/object_search/search_session.h"
#include "sim/measurement_world.h"
#include "sim/scene.h"

namespace ferret::sim {

struct EpisodeBudget {
  double seconds = 0.0;           // per step; used when > 0
  std::uint64_t simulations = 0;  // per step; used when seconds <= 0
};

struct SearchEpisodeResult {
  EpisodeOutcome outcome = EpisodeOutcome::kRunning;
  int steps = 0;
  double discounted_reward = 0.0;  // with the session's rewards and discount
  double planning_seconds = 0.0;
  double replay_seconds = 0.0;
  std::uint64_t fresh_simulations = 0;
  std::uint64_t replayed_histories = 0;
  int max_objects = 0;
};

// Called after every step with the session's statistics and the world's state.
using EpisodeTrace = std::function<void(const planner::object_search::SessionStep&,
                                        const planner::object_search::SearchSession&)>;

absl::StatusOr<SearchEpisodeResult> RunSearchEpisode(
    const Scene& scene, const planner::object_search::SessionOptions& session,
    const WorldOptions& world, const EpisodeBudget& budget, std::uint64_t seed,
    const EpisodeTrace& trace = {});

}  // namespace ferret::sim
