// ferret-planbench: episodes of a benchmark domain (Tiger, RockSample, Tag) planned by the
// POMCP engine; prints a table, or one JSON object with --json.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "planner/bench/episode_runner.h"
#include "planner/domains/rocksample.h"
#include "planner/domains/tag.h"
#include "planner/domains/tiger.h"

namespace {

using ferret::planner::Knowledge;
using ferret::planner::PomcpOptions;
using ferret::planner::bench::EpisodeOptions;
using ferret::planner::bench::EpisodeResult;

double PeakRssMb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0.0;
}

template <typename M>
std::vector<EpisodeResult> RunAll(const M& model, const PomcpOptions& options,
                                  const EpisodeOptions& episode, int episodes, std::uint64_t seed,
                                  int jobs, bool progress) {
  std::vector<EpisodeResult> results(static_cast<std::size_t>(episodes));
  std::atomic<int> next{0}, done{0};
  std::mutex print;
  auto work = [&] {
    for (int i = next++; i < episodes; i = next++) {
      results[static_cast<std::size_t>(i)] = ferret::planner::bench::RunEpisode(
          model, options, seed + static_cast<std::uint64_t>(i), episode);
      const int d = ++done;
      if (progress) {
        std::lock_guard lock(print);
        const auto& r = results[static_cast<std::size_t>(i)];
        std::fprintf(stderr, "  episode %d/%d: return %.2f, %d steps\n", d, episodes,
                     r.discounted_return, r.steps);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int j = 1; j < jobs; ++j) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  return results;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ferret-planbench: POMCP engine episodes on Tiger, RockSample or Tag"};
  std::string domain = "rocksample";
  int size = 7, rocks = 8, episodes = 20, threads = 1, jobs = 1, max_steps = 100;
  std::uint64_t sims = 0, seed = 1;
  double seconds = 0.0, exploration = -1.0;
  std::string knowledge = "legal";
  bool json = false, quick = false, no_reuse = false, progress = false;
  int particles = 1000;
  int options_expand = 1;
  bool options_greedy = false;
  app.add_option("--domain", domain, "tiger | rocksample | tag")
      ->check(CLI::IsMember({"tiger", "rocksample", "tag"}));
  app.add_option("--size", size, "RockSample grid size n")->check(CLI::Range(1, 64));
  app.add_option("--rocks", rocks, "RockSample rock count k")->check(CLI::Range(1, 16));
  app.add_option("--sims", sims, "simulations per move (default 1000 unless --seconds)");
  app.add_option("--seconds", seconds, "planning seconds per move")->check(CLI::Range(0.0, 600.0));
  app.add_option("--episodes", episodes, "episodes to run")->check(CLI::Range(1, 100000));
  app.add_option("--threads", threads, "search threads per planner")->check(CLI::Range(1, 256));
  app.add_option("--jobs", jobs, "episodes run at once (each with --threads threads)")
      ->check(CLI::Range(1, 256));
  app.add_option("--knowledge", knowledge,
                 "legal | preferred: the rollout policy (preferred = the domain's smart actions)")
      ->check(CLI::IsMember({"legal", "preferred"}));
  app.add_option("--seed", seed, "seed of episode 0; episode i uses seed + i");
  app.add_option("--max-steps", max_steps, "step limit per episode")->check(CLI::Range(1, 10000));
  app.add_option("--exploration", exploration, "UCB constant; negative = reward range");
  app.add_option("--particles", particles, "root particles")->check(CLI::Range(1, 10000000));
  app.add_option("--expand-count", options_expand, "visits before a node joins the tree")
      ->check(CLI::Range(1, 1000000));
  app.add_flag("--no-reuse", no_reuse, "rebuild the tree every step (as POMCP 1.0)");
  app.add_flag("--json", json, "print one JSON object instead of a table");
  app.add_flag("--quick", quick, "a smoke run: 3 episodes of 500 simulations per move");
  app.add_flag("--progress", progress, "print each finished episode on stderr");
  // POMCP's tree prior (10 visits at value 1.0 for preferred actions) measured worse on
  // RockSample(7,8) at 4,096 simulations per move (12.6 vs 21.7), so it is opt-in.
  std::string tree_knowledge = "legal";
  app.add_option("--tree-knowledge", tree_knowledge,
                 "legal | preferred: prior visits for preferred actions in the tree")
      ->check(CLI::IsMember({"legal", "preferred"}));
  bool trace = false;
  app.add_flag("--greedy-values", options_greedy,
               "also compute exploration-free root values (shown by --trace)");
  int greedy_min_visits = 100;
  app.add_option("--greedy-min-visits", greedy_min_visits,
                 "belief nodes below this many visits keep their Monte Carlo value")
      ->check(CLI::Range(1, 1000000000));
  app.add_flag("--trace", trace, "print every step (action, reward, root values) on stderr");
  CLI11_PARSE(app, argc, argv);

  if (quick) {
    episodes = std::min(episodes, 3);
    if (seconds <= 0 && sims == 0) sims = 500;
  }
  if (seconds <= 0 && sims == 0) sims = 1000;
  if (seconds > 0 && sims > 0) {
    std::cerr << "ferret-planbench: give --sims or --seconds, not both\n";
    return 2;
  }

  PomcpOptions options;
  options.threads = threads;
  options.exploration = exploration;
  options.particles = particles;
  options.reuse_tree = !no_reuse;
  options.expand_count = options_expand;
  options.greedy_values = options_greedy;
  options.greedy_min_visits = greedy_min_visits;
  Knowledge k = Knowledge::kLegal;
  ferret::planner::ParseKnowledge(knowledge, &k);
  options.rollout_knowledge = k;
  ferret::planner::ParseKnowledge(tree_knowledge, &k);
  options.tree_knowledge = k;
  if (const absl::Status s = options.Validate(); !s.ok()) {
    std::cerr << "ferret-planbench: " << s.message() << "\n";
    return 2;
  }
  EpisodeOptions episode;
  episode.max_steps = max_steps;
  episode.simulations_per_move = sims;
  episode.seconds_per_move = seconds;
  if (trace) {
    episode.trace = [](int step, const ferret::planner::PlanResult& plan, double reward,
                       bool terminal) {
      std::string values;
      for (const auto& a : plan.root) {
        values += fmt::format(" {}:{:.2f}/{}", a.action, a.value, a.visits);
      }
      values += " greedy";
      for (const auto& a : plan.greedy) values += fmt::format(" {}:{:.2f}", a.action, a.value);
      std::fprintf(stderr, "step %d action %d reward %.1f%s |%s\n", step, plan.action, reward,
                   terminal ? " terminal" : "", values.c_str());
    };
  }

  std::vector<EpisodeResult> results;
  std::string name = domain;
  if (domain == "rocksample") {
    name = fmt::format("rocksample({},{})", size, rocks);
    const ferret::planner::domains::RockSample model(size, rocks);
    results = RunAll(model, options, episode, episodes, seed, jobs, progress);
  } else if (domain == "tag") {
    const ferret::planner::domains::Tag model;
    results = RunAll(model, options, episode, episodes, seed, jobs, progress);
  } else {
    const ferret::planner::domains::Tiger model;
    results = RunAll(model, options, episode, episodes, seed, jobs, progress);
  }

  const double n = static_cast<double>(results.size());
  double sum = 0, sum_sq = 0, undiscounted = 0, steps = 0, plan_s = 0;
  std::uint64_t total_sims = 0;
  std::size_t peak_nodes = 0;
  int lost = 0, depletions = 0;
  for (const EpisodeResult& r : results) {
    sum += r.discounted_return;
    sum_sq += r.discounted_return * r.discounted_return;
    undiscounted += r.undiscounted_return;
    steps += r.steps;
    total_sims += r.simulations;
    plan_s += r.planning_seconds;
    peak_nodes = std::max(peak_nodes, r.peak_tree_nodes);
    lost += r.belief_lost ? 1 : 0;
    depletions += r.depletions;
  }
  const double mean = sum / n;
  const double var = n > 1 ? std::max(0.0, (sum_sq - n * mean * mean) / (n - 1)) : 0.0;
  const double stderr_return = std::sqrt(var / n);
  // Planning time is summed over episodes run at once, so this is per search thread-set.
  const double sims_per_second = plan_s > 0 ? static_cast<double>(total_sims) / plan_s : 0.0;

  nlohmann::json out = {
      {"domain", name},
      {"episodes", results.size()},
      {"sims_per_move", seconds > 0 ? nlohmann::json(nullptr) : nlohmann::json(sims)},
      {"seconds_per_move", seconds > 0 ? nlohmann::json(seconds) : nlohmann::json(nullptr)},
      {"threads", threads},
      {"jobs", jobs},
      {"knowledge", knowledge},
      {"tree_knowledge", tree_knowledge},
      {"tree_reuse", !no_reuse},
      {"mean_discounted_return", mean},
      {"stderr_discounted_return", stderr_return},
      {"mean_undiscounted_return", undiscounted / n},
      {"mean_steps", steps / n},
      {"sims_per_second", sims_per_second},
      {"mean_sims_per_move", steps > 0 ? static_cast<double>(total_sims) / steps : 0.0},
      {"peak_tree_nodes", peak_nodes},
      {"peak_rss_mb", PeakRssMb()},
      {"belief_lost_episodes", lost},
      {"depleted_updates", depletions},
      {"seed", seed},
  };
  if (json) {
    std::cout << out.dump() << "\n";
    return 0;
  }
  std::cout << fmt::format(
      "| domain | episodes | per move | threads | knowledge | discounted return | undiscounted "
      "| steps | sims/s | peak nodes | peak RSS MB |\n|---|---|---|---|---|---|---|---|---|---|"
      "---|\n| {} | {} | {} | {} | {} | {:.2f} +- {:.2f} | {:.2f} | {:.1f} | {:.0f} | {} | "
      "{:.1f} |\n",
      name, results.size(),
      seconds > 0 ? fmt::format("{} s", seconds) : fmt::format("{} sims", sims), threads, knowledge,
      mean, stderr_return, undiscounted / n, steps / n, sims_per_second, peak_nodes, PeakRssMb());
  if (lost > 0) std::cout << fmt::format("belief lost in {} episodes\n", lost);
  return 0;
}
