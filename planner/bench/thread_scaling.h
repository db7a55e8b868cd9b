// The engine's thread scaling on the same work. Episodes are no fair yardstick for it: a
// simulation's cost depends on the states an episode reaches (RockSample(7,8) runs 480k to
// 610k simulations/s at one thread depending on the budget per move alone), and a
// root-parallel search plays different episodes than one thread does. So this plans
// repeatedly from one fixed belief (the domain's initial belief, a fresh tree each plan):
//
// - root-parallel: one planner with `threads` threads, `threads * sims_per_thread`
//   simulations per plan (each thread's tree gets sims_per_thread);
// - independent: `threads` one-thread planners side by side on threads of their own,
//   sims_per_thread per plan each, started together: the work of as many separate processes
//   (which scale alike on this engine: two processes and two such threads of one process
//   finish the same episodes in the same wall time).
//
// Both rates are simulations per second of wall time over `plans` plans.
#pragma once

#include <chrono>
#include <cstdint>
#include <thread>
#include <vector>

#include "planner/pomcp.h"

namespace ferret::planner::bench {

struct ScalingResult {
  int threads = 1;
  double root_parallel_sims_per_second = 0.0;
  double independent_sims_per_second = 0.0;
  // Of the root-parallel plans' thread time, the share spent searching (the rest waited).
  double thread_busy = 0.0;
};

template <typename M>
requires HasInitialBelief<M> ScalingResult MeasureScaling(const M& model, PomcpOptions options,
                                                          int threads,
                                                          std::uint64_t sims_per_thread, int plans,
                                                          std::uint64_t seed) {
  using Clock = std::chrono::steady_clock;
  Rng belief_rng(seed ^ 0xD1B54A32D192ED03ULL);
  std::vector<typename M::State> belief;
  belief.reserve(static_cast<std::size_t>(options.particles));
  for (int i = 0; i < options.particles; ++i) {
    belief.push_back(model.SampleInitialState(belief_rng));
  }

  ScalingResult r;
  r.threads = threads;
  {
    options.threads = threads;
    Pomcp<M> planner(model, options, seed);
    std::uint64_t sims = 0;
    double search = 0.0, elapsed = 0.0;
    for (int p = 0; p < plans; ++p) {
      planner.Reset(belief);
      const PlanResult plan = planner.Plan(
          StopCondition::Simulations(sims_per_thread * static_cast<std::uint64_t>(threads)));
      sims += plan.stats.simulations;
      search += plan.stats.thread_search_seconds;
      elapsed += plan.stats.elapsed_seconds;
    }
    r.root_parallel_sims_per_second = elapsed > 0 ? static_cast<double>(sims) / elapsed : 0.0;
    r.thread_busy = elapsed > 0 ? search / (elapsed * threads) : 0.0;
  }
  {
    options.threads = 1;
    std::vector<std::uint64_t> sims(static_cast<std::size_t>(threads), 0);
    const auto run = [&](int i) {
      Pomcp<M> planner(model, options, seed + static_cast<std::uint64_t>(i));
      for (int p = 0; p < plans; ++p) {
        planner.Reset(belief);
        sims[static_cast<std::size_t>(i)] +=
            planner.Plan(StopCondition::Simulations(sims_per_thread)).stats.simulations;
      }
    };
    const auto start = Clock::now();
    std::vector<std::thread> others;
    for (int i = 1; i < threads; ++i) others.emplace_back(run, i);
    run(0);
    for (std::thread& t : others) t.join();
    const double wall = std::chrono::duration<double>(Clock::now() - start).count();
    std::uint64_t total = 0;
    for (std::uint64_t s : sims) total += s;
    r.independent_sims_per_second = wall > 0 ? static_cast<double>(total) / wall : 0.0;
  }
  return r;
}

}  // namespace ferret::planner::bench
