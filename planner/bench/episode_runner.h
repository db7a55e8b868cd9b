// Runs planning episodes of a model against a simulated world: the world is a separate copy of
// the true state stepped with its own generator; the planner only sees actions and
// observations. Used by ferret-planbench and by the planner tests.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "absl/status/status.h"
#include "planner/model.h"
#include "planner/pomcp.h"

namespace ferret::planner::bench {

struct EpisodeOptions {
  int max_steps = 100;
  std::uint64_t simulations_per_move = 1000;  // used when seconds_per_move <= 0
  double seconds_per_move = 0.0;
  // Called after every real step when set: step index, plan, reward, terminal.
  std::function<void(int, const PlanResult&, double, bool)> trace;
};

struct EpisodeResult {
  double discounted_return = 0.0;
  double undiscounted_return = 0.0;
  int steps = 0;
  bool terminal = false;
  std::uint64_t simulations = 0;
  double planning_seconds = 0.0;
  double thread_search_seconds = 0.0;  // PlanStats::thread_search_seconds, summed
  std::size_t peak_tree_nodes = 0;
  int depletions = 0;        // updates whose matching child had too few particles
  bool belief_lost = false;  // an update found no consistent particle; the episode stopped
};

// A model may know part of the true initial state (Tag: the robot's own cell). It then offers
// SampleBeliefGiven(truth, rng): a particle of the initial belief consistent with what the
// agent knows of `truth`.
template <typename M>
concept HasConditionedBelief = requires(const M& m, const typename M::State& s, Rng& rng) {
  { m.SampleBeliefGiven(s, rng) } -> std::same_as<typename M::State>;
};

template <typename M>
requires HasInitialBelief<M> EpisodeResult RunEpisode(const M& model, const PomcpOptions& options,
                                                      std::uint64_t seed,
                                                      const EpisodeOptions& episode) {
  Rng world_rng(seed * 0x9E3779B97F4A7C15ULL + 1);
  Rng belief_rng(seed ^ 0xD1B54A32D192ED03ULL);
  typename M::State truth = model.SampleInitialState(world_rng);
  std::vector<typename M::State> particles;
  particles.reserve(static_cast<std::size_t>(options.particles));
  for (int i = 0; i < options.particles; ++i) {
    if constexpr (HasConditionedBelief<M>) {
      particles.push_back(model.SampleBeliefGiven(truth, belief_rng));
    } else {
      particles.push_back(model.SampleInitialState(belief_rng));
    }
  }
  Pomcp<M> planner(model, options, seed);
  planner.Reset(std::move(particles));

  EpisodeResult r;
  double discount = 1.0;
  for (int step = 0; step < episode.max_steps; ++step) {
    const StopCondition stop = episode.seconds_per_move > 0
                                   ? StopCondition::Seconds(episode.seconds_per_move)
                                   : StopCondition::Simulations(episode.simulations_per_move);
    const PlanResult plan = planner.Plan(stop);
    r.simulations += plan.stats.simulations;
    r.planning_seconds += plan.stats.elapsed_seconds;
    r.thread_search_seconds += plan.stats.thread_search_seconds;
    r.peak_tree_nodes = std::max(r.peak_tree_nodes, plan.stats.tree_nodes);
    if (plan.action == kNoAction) break;
    const auto out = model.Step(truth, plan.action, world_rng);
    r.discounted_return += discount * out.reward;
    r.undiscounted_return += out.reward;
    discount *= model.Discount();
    r.steps = step + 1;
    if (episode.trace) episode.trace(step, plan, out.reward, out.terminal);
    if (out.terminal) {
      r.terminal = true;
      break;
    }
    UpdateStats us;
    if (!planner.Update(plan.action, out.observation, &us).ok()) {
      r.belief_lost = true;
      break;
    }
    r.depletions += us.depleted ? 1 : 0;
  }
  return r;
}

}  // namespace ferret::planner::bench
