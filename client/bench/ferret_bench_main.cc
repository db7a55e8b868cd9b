// ferret-bench: scenes x planners x trials as concurrent sessions against one or several
// ferretd endpoints (the trials in bench_trials.h, the report in bench_report.h). Every finished
// trial is appended to a JSONL results file, so an interrupted run resumes where it stopped; the
// report is the appendix's table (95 % CI of the discounted reward | steps | success within the
// step limit) per scene and planner, with the server-side timings beside it, as Markdown and JSON
// (the keys of ferret-searchbench --json), each planner's trial-by-trial difference from a baseline
// planner (trial t of every planner uses seed + t), and box plots per object count
// (scripts/plot-bench.py, matplotlib).
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "client/bench/bench_report.h"
#include "client/bench/bench_trials.h"
#include "client/connection.h"
#include "planner/object_search/planner_variant.h"
#include "sim/scene_yaml.h"

int main(int argc, char** argv) {
  ferret::client::ConnectionOptions connection =
      ferret::client::ConnectionOptions::FromEnvironment();
  CLI::App app{"ferret-bench: benchmark planners over many sessions against ferretd"};
  std::vector<std::string> servers, scene_files;
  namespace os = ferret::planner::object_search;
  // GPOMCP against its ablation without reuse, the appendix's comparison, by default.
  const std::string gpomcp(os::ToString(os::PlannerKind::kGpomcp));
  const std::string pomcp_f(os::ToString(os::PlannerKind::kPomcpF));
  std::vector<std::string> planners = {gpomcp, pomcp_f};
  int trials = 5, concurrency = 4;
  double budget_seconds = 0.0;
  std::uint64_t budget_sims = 0, seed = 1;
  std::string results_file = "ferret-bench-results.jsonl", json_file, markdown_file, plots_dir;
  app.add_option("--servers", servers, "ferretd endpoints HOST:PORT (default FERRET_SERVER)")
      ->delimiter(',');
  app.add_option("--token", connection.token, "bearer token (env FERRET_TOKEN)");
  app.add_option("--scenes", scene_files, "scene YAML files")->required();
  app.add_option("--planners", planners, os::PlannerVariantNames(","))
      ->delimiter(',')
      ->check(CLI::IsMember(os::PlannerVariantNameList()));
  app.add_option("--trials", trials, "trials per scene and planner")->check(CLI::Range(1, 10000));
  app.add_option("--concurrency", concurrency, "sessions at once")->check(CLI::Range(1, 1024));
  app.add_option("--budget-seconds", budget_seconds, "planning seconds per step (default 1)");
  app.add_option("--budget-sims", budget_sims, "simulations per step (instead of seconds)");
  app.add_option("--seed", seed, "trial t of every planner uses world and session seed+t");
  app.add_option("--results", results_file, "JSONL of finished trials (resumed when present)");
  app.add_option("--json", json_file, "write the report as JSON");
  app.add_option("--markdown", markdown_file, "write the report as Markdown");
  app.add_option("--plots", plots_dir, "write box plots (PNG) into this directory");
  std::string baseline;
  app.add_option("--baseline", baseline,
                 "planner the others are compared with trial by trial (default pomcp_f when it "
                 "runs beside another planner; none: no comparison)");
  std::string mode = "measurement";
  app.add_option("--mode", mode,
                 "measurement | sensor (rendered 640x480 frames, perception in the server)")
      ->check(CLI::IsMember({"measurement", "sensor"}));
  std::string frames = "cloud";
  app.add_option("--frames", frames,
                 "cloud | depth: sensor frames carry the organized cloud or a 16-bit depth image")
      ->check(CLI::IsMember({"cloud", "depth"}));
  CLI11_PARSE(app, argc, argv);
  if (servers.empty()) servers.push_back(connection.server);
  if (baseline.empty() && planners.size() > 1 &&
      std::find(planners.begin(), planners.end(), pomcp_f) != planners.end()) {
    baseline = pomcp_f;
  }
  if (baseline == "none") baseline.clear();
  if (!baseline.empty() &&
      std::find(planners.begin(), planners.end(), baseline) == planners.end()) {
    std::fprintf(stderr, "ferret-bench: --baseline '%s' is not one of --planners (or none)\n",
                 baseline.c_str());
    return 2;
  }
  if (budget_seconds <= 0.0 && budget_sims == 0) budget_seconds = 1.0;
  // Trials of the two modes are different experiments: the mode is part of the budget tag
  // (and with it of every trial's key and of the plots' selection).
  const std::string budget_tag =
      (budget_sims > 0 ? fmt::format("{}sims", budget_sims) : fmt::format("{}s", budget_seconds)) +
      (mode == "sensor" ? "-sensor" : "") + (mode == "sensor" && frames == "depth" ? "-depth" : "");

  namespace bench = ferret::client::bench;
  bench::BenchRun run;
  for (const std::string& f : scene_files) {
    auto s = ferret::sim::LoadSceneFile(f);
    if (!s.ok()) {
      std::fprintf(stderr, "ferret-bench: %s\n", std::string(s.status().message()).c_str());
      return 2;
    }
    run.scenes.push_back(*std::move(s));
  }
  run.planners = planners;
  run.trials = trials;
  run.seed = seed;
  run.budget_seconds = budget_seconds;
  run.budget_sims = budget_sims;
  run.sensor_frames = mode == "sensor";
  run.frame_geometry = ferret::client::FrameGeometryFromName(frames);
  run.budget_tag = budget_tag;
  run.connection = connection;
  run.servers = servers;

  std::map<std::string, nlohmann::json> done = bench::LoadFinishedTrials(results_file);
  const std::vector<bench::Job> jobs = bench::AllJobs(run);
  std::vector<bench::Job> todo;
  for (const bench::Job& j : jobs) {
    if (done.count(j.key) == 0) todo.push_back(j);
  }
  if (!done.empty()) {
    std::fprintf(stderr, "ferret-bench: %zu of %zu trials already in %s, running the other %zu\n",
                 jobs.size() - todo.size(), jobs.size(), results_file.c_str(), todo.size());
  }
  const int errors = bench::RunTrials(run, todo, concurrency, results_file, done);

  const bench::BenchReport report = bench::MakeReport(run, jobs, done, baseline);
  const std::string& md = report.markdown;
  std::printf("%s", md.c_str());
  if (!markdown_file.empty()) std::ofstream(markdown_file) << md;
  if (!json_file.empty()) std::ofstream(json_file) << report.json.dump(2) << "\n";
  if (!plots_dir.empty()) {
    const std::string command = fmt::format(
        "/usr/bin/python3 '{}/scripts/plot-bench.py' --results '{}' --budget '{}' "
        "--out '{}'",
        FERRET_SOURCE_DIR, results_file, budget_tag, plots_dir);
    if (std::system(command.c_str()) != 0) {
      std::fprintf(stderr, "ferret-bench: plotting failed (python3-matplotlib installed?)\n");
      return 1;
    }
  }
  return errors == 0 ? 0 : 1;
}
