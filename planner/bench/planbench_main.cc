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
#include "planner/bench/thread_scaling.h"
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

struct EpisodeSummary {
  double mean = 0, stderr_return = 0, mean_undiscounted = 0, mean_steps = 0;
  double sims_per_second = 0, sims_per_move = 0, thread_busy = 0;
  std::size_t peak_nodes = 0;
  int lost = 0, depletions = 0;
};

EpisodeSummary Summarise(const std::vector<EpisodeResult>& results, int threads) {
  EpisodeSummary e;
  const double n = static_cast<double>(results.size());
  double sum = 0, sum_sq = 0, undiscounted = 0, steps = 0, plan_s = 0, search_s = 0;
  std::uint64_t total_sims = 0;
  for (const EpisodeResult& r : results) {
    sum += r.discounted_return;
    sum_sq += r.discounted_return * r.discounted_return;
    undiscounted += r.undiscounted_return;
    steps += r.steps;
    total_sims += r.simulations;
    plan_s += r.planning_seconds;
    search_s += r.thread_search_seconds;
    e.peak_nodes = std::max(e.peak_nodes, r.peak_tree_nodes);
    e.lost += r.belief_lost ? 1 : 0;
    e.depletions += r.depletions;
  }
  e.mean = sum / n;
  const double var = n > 1 ? std::max(0.0, (sum_sq - n * e.mean * e.mean) / (n - 1)) : 0.0;
  e.stderr_return = std::sqrt(var / n);
  e.mean_undiscounted = undiscounted / n;
  e.mean_steps = steps / n;
  // Planning time is summed over episodes run at once, so this is per search thread-set.
  e.sims_per_second = plan_s > 0 ? static_cast<double>(total_sims) / plan_s : 0.0;
  e.sims_per_move = steps > 0 ? static_cast<double>(total_sims) / steps : 0.0;
  e.thread_busy = plan_s > 0 ? search_s / (plan_s * threads) : 0.0;
  return e;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ferret-planbench: POMCP engine episodes on Tiger, RockSample or Tag"};
  std::string domain = "rocksample";
  int size = 7, rocks = 8, episodes = 20, jobs = 1, max_steps = 100;
  std::vector<int> thread_counts = {1};
  int scaling_plans = 0;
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
  app.add_option("--threads", thread_counts,
                 "search threads per planner; a list (1,2) runs each and compares them on the "
                 "same work")
      ->delimiter(',')
      ->check(CLI::Range(1, 256));
  app.add_option("--scaling-plans", scaling_plans,
                 "plans from the initial belief per thread count for the same-work comparison "
                 "(default 20 when --threads lists several counts and --sims is given, else none)")
      ->check(CLI::Range(0, 100000));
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

  // By default only with a budget in simulations (the comparison gives each thread --sims).
  if (scaling_plans == 0 && thread_counts.size() > 1 && seconds <= 0) scaling_plans = 20;
  if (scaling_plans > 0 && seconds > 0) {
    std::cerr << "ferret-planbench: the same-work comparison needs --sims (per thread)\n";
    return 2;
  }

  PomcpOptions options;
  options.threads = thread_counts.front();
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

  // Runs `body(model)` with the domain's model.
  const auto with_model = [&](auto&& body) {
    if (domain == "rocksample") {
      body(ferret::planner::domains::RockSample(size, rocks));
    } else if (domain == "tag") {
      body(ferret::planner::domains::Tag());
    } else {
      body(ferret::planner::domains::Tiger());
    }
  };
  const std::string name =
      domain == "rocksample" ? fmt::format("rocksample({},{})", size, rocks) : domain;
  const std::string per_move =
      seconds > 0 ? fmt::format("{} s", seconds) : fmt::format("{} sims", sims);

  std::vector<nlohmann::json> runs;
  std::string table =
      "| domain | episodes | per move | threads | knowledge | discounted return | undiscounted "
      "| steps | sims/s | peak nodes | peak RSS MB |\n|---|---|---|---|---|---|---|---|---|---|"
      "---|\n";
  std::string notes;
  for (int threads : thread_counts) {
    options.threads = threads;
    std::vector<EpisodeResult> results;
    with_model([&](const auto& model) {
      results = RunAll(model, options, episode, episodes, seed, jobs, progress);
    });
    const EpisodeSummary e = Summarise(results, threads);
    runs.push_back({
        {"domain", name},
        {"episodes", results.size()},
        {"sims_per_move", seconds > 0 ? nlohmann::json(nullptr) : nlohmann::json(sims)},
        {"seconds_per_move", seconds > 0 ? nlohmann::json(seconds) : nlohmann::json(nullptr)},
        {"threads", threads},
        {"jobs", jobs},
        {"knowledge", knowledge},
        {"tree_knowledge", tree_knowledge},
        {"tree_reuse", !no_reuse},
        {"mean_discounted_return", e.mean},
        {"stderr_discounted_return", e.stderr_return},
        {"mean_undiscounted_return", e.mean_undiscounted},
        {"mean_steps", e.mean_steps},
        {"sims_per_second", e.sims_per_second},
        {"thread_busy", e.thread_busy},
        {"mean_sims_per_move", e.sims_per_move},
        {"peak_tree_nodes", e.peak_nodes},
        {"peak_rss_mb", PeakRssMb()},
        {"belief_lost_episodes", e.lost},
        {"depleted_updates", e.depletions},
        {"seed", seed},
    });
    table += fmt::format(
        "| {} | {} | {} | {} | {} | {:.2f} +- {:.2f} | {:.2f} | {:.1f} | {:.0f} | {} | {:.1f} |\n",
        name, results.size(), per_move, threads, knowledge, e.mean, e.stderr_return,
        e.mean_undiscounted, e.mean_steps, e.sims_per_second, e.peak_nodes, PeakRssMb());
    if (e.lost > 0)
      notes += fmt::format("threads {}: belief lost in {} episodes\n", threads, e.lost);
  }

  std::vector<nlohmann::json> scaling;
  if (scaling_plans > 0) {
    table += fmt::format(
        "\nSame work ({} plans from the initial belief, {} simulations per thread each):\n\n"
        "| threads | root-parallel sims/s | independent searches sims/s | ratio | busy |\n"
        "|---|---|---|---|---|\n",
        scaling_plans, sims);
    for (int threads : thread_counts) {
      ferret::planner::bench::ScalingResult r;
      with_model([&](const auto& model) {
        r = ferret::planner::bench::MeasureScaling(model, options, threads, sims, scaling_plans,
                                                   seed);
      });
      const double ratio = r.independent_sims_per_second > 0
                               ? r.root_parallel_sims_per_second / r.independent_sims_per_second
                               : 0.0;
      scaling.push_back({{"threads", threads},
                         {"root_parallel_sims_per_second", r.root_parallel_sims_per_second},
                         {"independent_sims_per_second", r.independent_sims_per_second},
                         {"ratio", ratio},
                         {"thread_busy", r.thread_busy}});
      table += fmt::format("| {} | {:.0f} | {:.0f} | {:.3f} | {:.3f} |\n", threads,
                           r.root_parallel_sims_per_second, r.independent_sims_per_second, ratio,
                           r.thread_busy);
    }
  }

  if (json) {
    if (runs.size() == 1 && scaling.empty()) {
      std::cout << runs.front().dump() << "\n";
    } else {
      std::cout << nlohmann::json{{"runs", runs}, {"scaling", scaling}}.dump() << "\n";
    }
    return 0;
  }
  std::cout << table << notes;
  return 0;
}
