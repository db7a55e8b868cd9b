// ferret-searchbench: the paper's experiments on the measurement-level world: scenes x planners
// x trials, in parallel, printed as the appendix's table (95 % confidence interval of the
// discounted cumulative reward | steps | success rate within the step limit), and each
// planner's paired difference from a baseline planner: trial i of every planner meets the same
// world draws (seed + i), so the per-trial differences have a tighter interval than the two
// means' intervals allow.
#include <algorithm>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "planner/bench/search_report.h"
#include "planner/bench/search_trials.h"
#include "planner/object_search/planner_variant.h"
#include "planner/pomcp_options.h"
#include "sim/scene_yaml.h"

namespace {

using namespace ferret::planner::object_search;  // NOLINT(google-build-using-namespace)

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
  std::size_t history_mb = ferret::planner::PomcpOptions{}.trajectory_budget_bytes >> 20;
  app.add_option("--history-budget-mb", history_mb,
                 "memory of the recorded histories per search, MiB (recording stops there)")
      ->check(CLI::Range(1, 1 << 20));
  std::size_t node_budget =
      ferret::planner::object_search::SessionOptions::DefaultPomcpOptions().node_budget;
  app.add_option("--node-budget", node_budget,
                 "tree nodes per search (the tree stops growing there)")
      ->check(CLI::Range(std::size_t{1000}, std::size_t{1} << 32));
  app.add_flag("--quick", quick, "smoke run: 2 trials at 300 simulations per step");
  app.add_flag("--progress", progress, "print each finished trial on stderr");
  bool trace = false;
  app.add_flag("--trace", trace, "print every step of every trial on stderr (use with --jobs 1)");
  app.add_option("--baseline", baseline_arg,
                 "planner the others are compared with trial by trial (default pomcp_f when it "
                 "runs beside another planner; none: no comparison)");
  app.add_option("--json", json_path, "write the results as a JSON array to this file");
  bool summary_only = false;
  std::string markdown_path;
  app.add_flag("--summary", summary_only,
               "print only the summary: one line per planner across all scenes");
  app.add_option("--markdown", markdown_path, "write the whole Markdown report to this file");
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
  namespace bench = ferret::planner::bench;
  bench::SearchRun run;
  for (const std::string& p : scene_paths) {
    auto s = ferret::sim::LoadSceneFile(p);
    if (!s.ok()) {
      std::cerr << "ferret-searchbench: " << s.status().message() << "\n";
      return 2;
    }
    run.scenes.push_back(*std::move(s));
  }
  SessionOptions& base = run.base;
  base.max_steps = max_steps;
  base.pomcp.particles = particles;
  base.pomcp.trajectory_budget_bytes = history_mb << 20;
  base.pomcp.node_budget = node_budget;
  base.grid.resolution = grid_resolution;
  base.allow_coarse_grid = true;
  base.model.reward_step = r_min;
  base.model.n_odds = n_odds;
  base.model.self_occlusion = self_occlusion;
  if (const absl::Status s = base.Validate(); !s.ok()) {
    std::cerr << "ferret-searchbench: " << s.message() << "\n";
    return 2;
  }
  run.planners = planners;
  run.trials = trials;
  run.seed = seed;
  run.budget = {budget_seconds, budget_sims};
  run.jobs = jobs;
  run.trace = trace;
  run.progress = progress;

  const bench::SearchTrials results = bench::RunSearchTrials(run);
  const bench::SearchReport report = bench::MakeSearchReport(run, results, baseline);
  std::cout << (summary_only ? report.summary : report.markdown);
  std::cerr << report.failure_lines;
  if (!markdown_path.empty()) {
    std::ofstream f(markdown_path);
    f << report.markdown;
    if (!f) {
      std::cerr << "ferret-searchbench: cannot write " << markdown_path << "\n";
      return 1;
    }
  }
  const nlohmann::json& out = report.json;
  const int failures = report.failures;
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
