// ferret-searchbench: the paper's experiments on the measurement-level world: scenes x planners
// x trials, in parallel, printed as the appendix's table (95 % confidence interval of the
// discounted cumulative reward | steps | success rate within the step limit), and each
// planner's paired difference from a baseline planner: trial i of every planner meets the same
// world draws (seed + i), so the per-trial differences have a tighter interval than the two
// means' intervals allow.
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

#include "planner/bench/paired_report.h"
#include "planner/stats.h"
#include "sim/scene_yaml.h"
#include "sim/search_episode.h"

namespace {

using namespace ferret::planner::object_search;  // NOLINT(google-build-using-namespace)
using namespace ferret::sim;                     // NOLINT(google-build-using-namespace)

using Summary = ferret::planner::MeanCi;
inline Summary Summarise(const std::vector<double>& v) { return ferret::planner::MeanWithCi95(v); }

struct Job {
  int scene, planner, trial;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ferret-searchbench: GPOMCP and its baselines on the scene suite"};
  std::vector<std::string> scene_paths;
  std::string planners_arg = "gpomcp,pomcp_f";
  int trials = 20, jobs = 2, max_steps = 50, particles = 500;
  double budget_seconds = 0.0, grid_resolution = 0.02, r_min = -20.0;
  std::uint64_t budget_sims = 0, seed = 1;
  int n_odds = 2;
  bool self_occlusion = false;
  bool quick = false, progress = false;
  std::string json_path;
  std::string baseline_arg;
  app.add_option("--scenes", scene_paths, "scene YAML files")->required()->check(CLI::ExistingFile);
  app.add_option("--planners", planners_arg, "comma-separated: " + PlannerVariantNames());
  app.add_option("--trials", trials, "trials per scene and planner")->check(CLI::Range(1, 10000));
  app.add_option("--budget-seconds", budget_seconds, "planning seconds per step");
  app.add_option("--budget-sims", budget_sims, "simulations per step (default 2000)");
  app.add_option("--jobs", jobs, "trials run at once")->check(CLI::Range(1, 256));
  app.add_option("--seed", seed, "seed of trial 0; trial i uses seed + i");
  app.add_option("--max-steps", max_steps, "step limit (success = declared within it)");
  app.add_option("--particles", particles, "root particles")->check(CLI::Range(1, 1000000));
  app.add_option("--grid-resolution", grid_resolution,
                 "grid world cell size, metres (coarser than the target allowed here, for the "
                 "appendix H ablation)");
  app.add_option("--r-min", r_min, "reward per step R_min (< 0)");
  app.add_flag("--self-occlusion", self_occlusion,
               "an object's own box hides its octants that face away from the camera");
  app.add_option("--n-odds", n_odds, "octants averaged by declare/remove tests")
      ->check(CLI::Range(1, 8));
  app.add_flag("--quick", quick, "smoke run: 2 trials at 300 simulations per step");
  app.add_flag("--progress", progress, "print each finished trial on stderr");
  bool trace = false;
  app.add_flag("--trace", trace, "print every step of every trial on stderr (use with --jobs 1)");
  app.add_option("--baseline", baseline_arg,
                 "planner the others are compared with trial by trial (default pomcp_f when it "
                 "runs beside another planner; none: no comparison)");
  app.add_option("--json", json_path, "write the results as a JSON array to this file");
  CLI11_PARSE(app, argc, argv);

  if (budget_seconds > 0 && budget_sims > 0) {
    std::cerr << "ferret-searchbench: give --budget-seconds or --budget-sims, not both\n";
    return 2;
  }
  if (quick) {
    trials = std::min(trials, 2);
    if (budget_seconds <= 0 && budget_sims == 0) budget_sims = 300;
  }
  if (budget_seconds <= 0 && budget_sims == 0) budget_sims = 2000;

  std::vector<PlannerKind> planners;
  for (std::size_t b = 0; b <= planners_arg.size();) {
    const std::size_t e = std::min(planners_arg.find(',', b), planners_arg.size());
    PlannerKind k;
    const std::string name = planners_arg.substr(b, e - b);
    if (!ParsePlannerKind(name, &k)) {
      std::cerr << "ferret-searchbench: unknown planner '" << name << "' (" << PlannerVariantNames()
                << ")\n";
      return 2;
    }
    planners.push_back(k);
    b = e + 1;
  }
  int baseline = -1;  // index into planners
  if (baseline_arg.empty()) {
    const auto it = std::find(planners.begin(), planners.end(), PlannerKind::kPomcpF);
    if (it != planners.end() && planners.size() > 1)
      baseline = static_cast<int>(it - planners.begin());
  } else if (baseline_arg != "none") {
    PlannerKind k;
    const auto it = ParsePlannerKind(baseline_arg, &k)
                        ? std::find(planners.begin(), planners.end(), k)
                        : planners.end();
    if (it == planners.end()) {
      std::cerr << "ferret-searchbench: --baseline '" << baseline_arg
                << "' is not one of --planners (or none)\n";
      return 2;
    }
    baseline = static_cast<int>(it - planners.begin());
  }
  std::vector<Scene> scenes;
  for (const std::string& p : scene_paths) {
    auto s = LoadSceneFile(p);
    if (!s.ok()) {
      std::cerr << "ferret-searchbench: " << s.status().message() << "\n";
      return 2;
    }
    scenes.push_back(*std::move(s));
  }
  SessionOptions base;
  base.max_steps = max_steps;
  base.pomcp.particles = particles;
  base.pomcp.max_particles_per_node = particles;
  base.grid.resolution = grid_resolution;
  base.allow_coarse_grid = true;
  base.model.reward_step = r_min;
  base.model.n_odds = n_odds;
  base.model.self_occlusion = self_occlusion;
  if (const absl::Status s = base.Validate(); !s.ok()) {
    std::cerr << "ferret-searchbench: " << s.message() << "\n";
    return 2;
  }
  const EpisodeBudget budget{budget_seconds, budget_sims};

  std::vector<Job> work;
  for (int s = 0; s < static_cast<int>(scenes.size()); ++s) {
    for (int p = 0; p < static_cast<int>(planners.size()); ++p) {
      for (int t = 0; t < trials; ++t) work.push_back({s, p, t});
    }
  }
  std::vector<SearchEpisodeResult> results(work.size());
  std::vector<std::string> errors(work.size());
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0};
  std::mutex print;
  auto run = [&] {
    for (std::size_t i = next++; i < work.size(); i = next++) {
      const Job& j = work[i];
      SessionOptions o = base;
      o.planner = planners[static_cast<std::size_t>(j.planner)];
      EpisodeTrace tracer;
      if (trace) {
        tracer = [&](const SessionStep& st, const SearchSession& session) {
          std::string probs;
          const std::vector<double> p = session.TargetProbabilities();
          for (std::size_t k = 0; k < p.size(); ++k) {
            probs += fmt::format(" {}:{:.2f}", session.objects()[k].id, p[k]);
          }
          std::lock_guard lock(print);
          std::fprintf(
              stderr,
              "    step %2d: %-22s value %8.1f  objects %zu (+%d)  sims %llu, replayed %llu, "
              "kept %llu, update %.1f ms, plan %.1f ms | P(target)%s\n",
              session.steps(), session.ActionName(st.action).c_str(), st.plan.expected_value,
              session.objects().size(), st.new_objects,
              static_cast<unsigned long long>(st.plan.simulations),
              static_cast<unsigned long long>(st.replayed),
              static_cast<unsigned long long>(st.inherited_visits), 1e3 * st.update_seconds,
              1e3 * st.plan.elapsed_seconds, probs.c_str());
        };
      }
      auto r = RunSearchEpisode(scenes[static_cast<std::size_t>(j.scene)], o, WorldOptions{},
                                budget, seed + static_cast<std::uint64_t>(j.trial), tracer);
      if (r.ok()) {
        results[i] = *r;
      } else {
        errors[i] = std::string(r.status().message());
      }
      const int d = ++done;
      if (progress) {
        std::lock_guard lock(print);
        std::fprintf(stderr, "  %d/%zu %s %s trial %d: %s, %d steps, %.1f\n", d, work.size(),
                     scenes[static_cast<std::size_t>(j.scene)].name.c_str(),
                     std::string(ToString(o.planner)).c_str(), j.trial,
                     errors[i].empty() ? std::string(ToString(results[i].outcome)).c_str()
                                       : errors[i].c_str(),
                     results[i].steps, results[i].discounted_reward);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < jobs; ++k) pool.emplace_back(run);
  run();
  for (auto& t : pool) t.join();

  nlohmann::json out = nlohmann::json::array();
  std::cout << fmt::format("per-step budget: {}\n\n",
                           budget_seconds > 0 ? fmt::format("{} s", budget_seconds)
                                              : fmt::format("{} simulations", budget_sims));
  std::cout << "| scene | planner | discounted reward (95% CI) | steps (95% CI) | success |\n"
               "|---|---|---|---|---|\n";
  int failures = 0;
  // Per scene and planner, the discounted reward of each trial (NaN where it failed).
  const auto np = static_cast<int>(planners.size());
  std::vector<std::vector<double>> by_trial(
      scenes.size() * planners.size(),
      std::vector<double>(static_cast<std::size_t>(trials), std::nan("")));
  for (std::size_t i = 0; i < work.size(); ++i) {
    if (!errors[i].empty()) continue;
    by_trial[static_cast<std::size_t>(work[i].scene * np + work[i].planner)]
            [static_cast<std::size_t>(work[i].trial)] = results[i].discounted_reward;
  }
  for (int s = 0; s < static_cast<int>(scenes.size()); ++s) {
    for (int p = 0; p < static_cast<int>(planners.size()); ++p) {
      std::vector<double> reward, steps;
      double plan_s = 0, replay_s = 0;
      std::uint64_t fresh = 0, replayed = 0;
      int success = 0, n = 0;
      for (std::size_t i = 0; i < work.size(); ++i) {
        if (work[i].scene != s || work[i].planner != p) continue;
        if (!errors[i].empty()) {
          ++failures;
          std::cerr << "ferret-searchbench: trial failed: " << errors[i] << "\n";
          continue;
        }
        const SearchEpisodeResult& r = results[i];
        ++n;
        reward.push_back(r.discounted_reward);
        steps.push_back(r.steps);
        success += r.outcome == EpisodeOutcome::kFound ? 1 : 0;
        plan_s += r.planning_seconds;
        replay_s += r.replay_seconds;
        fresh += r.fresh_simulations;
        replayed += r.replayed_histories;
      }
      const Summary rs = Summarise(reward), ss = Summarise(steps);
      const std::string planner(ToString(planners[static_cast<std::size_t>(p)]));
      const double rate = n > 0 ? static_cast<double>(success) / n : 0.0;
      std::cout << fmt::format("| {} | {} | {:.1f} +- {:.1f} | {:.1f} +- {:.1f} | {:.0f} % |\n",
                               scenes[static_cast<std::size_t>(s)].name, planner, rs.mean, rs.ci95,
                               ss.mean, ss.ci95, 100.0 * rate);
      const double total_steps = std::max(1.0, ss.mean * n);
      out.push_back({{"scene", scenes[static_cast<std::size_t>(s)].name},
                     {"planner", planner},
                     {"trials", n},
                     {"success_rate", rate},
                     {"mean_discounted_reward", rs.mean},
                     {"ci95_discounted_reward", rs.ci95},
                     {"mean_steps", ss.mean},
                     {"ci95_steps", ss.ci95},
                     {"mean_planning_seconds", plan_s / total_steps},
                     {"replayed_simulation_share",
                      fresh + replayed > 0
                          ? static_cast<double>(replayed) / static_cast<double>(fresh + replayed)
                          : 0.0},
                     // Rebuilding by replay against simulating afresh, per history.
                     {"replayed_histories", replayed},
                     {"replay_seconds_total", replay_s},
                     {"replayed_per_second", replay_s > 0 ? replayed / replay_s : 0.0},
                     {"fresh_simulations", fresh},
                     {"fresh_per_second", plan_s > 0 ? fresh / plan_s : 0.0}});
      nlohmann::json& entry = out.back();
      entry["discounted_rewards"] = nlohmann::json::array();
      for (double v : by_trial[static_cast<std::size_t>(s * np + p)]) {
        entry["discounted_rewards"].push_back(std::isnan(v) ? nlohmann::json(nullptr)
                                                            : nlohmann::json(v));
      }
    }
  }
  if (baseline >= 0) {
    const std::string base_name(ToString(planners[static_cast<std::size_t>(baseline)]));
    std::cout << ferret::planner::bench::PairedTableHeader(base_name);
    for (int s = 0; s < static_cast<int>(scenes.size()); ++s) {
      const auto& theirs = by_trial[static_cast<std::size_t>(s * np + baseline)];
      for (int p = 0; p < np; ++p) {
        if (p == baseline) continue;
        const ferret::planner::PairedDifference d =
            ferret::planner::Paired(by_trial[static_cast<std::size_t>(s * np + p)], theirs);
        std::cout << ferret::planner::bench::PairedTableRow(
            scenes[static_cast<std::size_t>(s)].name,
            ToString(planners[static_cast<std::size_t>(p)]), d);
        out[static_cast<std::size_t>(s * np + p)]["paired"] =
            ferret::planner::bench::PairedJson(base_name, d);
      }
    }
  }
  if (!json_path.empty()) {
    std::ofstream f(json_path);
    f << out.dump(2) << "\n";
    if (!f) {
      std::cerr << "ferret-searchbench: cannot write " << json_path << "\n";
      return 1;
    }
  }
  return failures > 0 ? 1 : 0;
}
