// ferret-bench: scenes x planners x trials as concurrent sessions against one or several
// ferretd endpoints. Every finished trial is appended to a JSONL results file, so an
// interrupted run resumes where it stopped; the report is the appendix's table (95 % CI of the
// discounted reward | steps | success within the step limit) per scene and planner, with the
// server-side timings beside it, as Markdown and JSON (the keys of ferret-searchbench --json),
// each planner's trial-by-trial difference from a baseline planner (trial t of every planner
// uses seed + t), and box plots per object count (scripts/plot-bench.py, matplotlib).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "client/connection.h"
#include "client/convert/scene_convert.h"
#include "client/sim/remote_episode.h"
#include "planner/bench/paired_report.h"
#include "planner/object_search/planner_variant.h"
#include "planner/stats.h"
#include "sim/scene_yaml.h"

namespace {

namespace sim = ferret::sim;
using Clock = std::chrono::steady_clock;

struct Job {
  std::size_t scene = 0;
  std::string planner;
  int trial = 0;
  std::string key;
};

std::string Duration(double s) {
  const auto t = static_cast<int>(std::lround(s));
  return t >= 3600 ? fmt::format("{}h{:02}m", t / 3600, t / 60 % 60)
                   : fmt::format("{}m{:02}s", t / 60, t % 60);
}

}  // namespace

int main(int argc, char** argv) {
  ferret::client::ConnectionOptions connection =
      ferret::client::ConnectionOptions::FromEnvironment();
  CLI::App app{"ferret-bench: benchmark planners over many sessions against ferretd"};
  std::vector<std::string> servers, scene_files;
  std::vector<std::string> planners = {"gpomcp", "pomcp_f"};
  int trials = 5, concurrency = 4;
  double budget_seconds = 0.0;
  std::uint64_t budget_sims = 0, seed = 1;
  std::string results_file = "ferret-bench-results.jsonl", json_file, markdown_file, plots_dir;
  app.add_option("--servers", servers, "ferretd endpoints HOST:PORT (default FERRET_SERVER)")
      ->delimiter(',');
  app.add_option("--token", connection.token, "bearer token (env FERRET_TOKEN)");
  app.add_option("--scenes", scene_files, "scene YAML files")->required();
  app.add_option("--planners", planners, ferret::planner::object_search::PlannerVariantNames(","))
      ->delimiter(',')
      ->check(CLI::IsMember(ferret::planner::object_search::PlannerVariantNameList()));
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
  CLI11_PARSE(app, argc, argv);
  if (servers.empty()) servers.push_back(connection.server);
  if (baseline.empty() && planners.size() > 1 &&
      std::find(planners.begin(), planners.end(), "pomcp_f") != planners.end()) {
    baseline = "pomcp_f";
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
      (mode == "sensor" ? "-sensor" : "");

  std::vector<sim::Scene> scenes;
  for (const std::string& f : scene_files) {
    auto s = sim::LoadSceneFile(f);
    if (!s.ok()) {
      std::fprintf(stderr, "ferret-bench: %s\n", std::string(s.status().message()).c_str());
      return 2;
    }
    scenes.push_back(*std::move(s));
  }

  // What is done already.
  std::map<std::string, nlohmann::json> done;
  {
    std::ifstream in(results_file);
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      try {
        nlohmann::json j = nlohmann::json::parse(line);
        done[j.at("key").get<std::string>()] = j;
      } catch (const std::exception&) {
        // A line cut by an interrupted write: the trial runs again.
      }
    }
  }
  std::vector<Job> jobs, todo;
  for (std::size_t s = 0; s < scenes.size(); ++s) {
    for (const std::string& p : planners) {
      for (int t = 0; t < trials; ++t) {
        Job j{s, p, t, fmt::format("{}|{}|{}|{}|{}", scenes[s].name, p, t, budget_tag, seed)};
        jobs.push_back(j);
        if (done.count(j.key) == 0) todo.push_back(j);
      }
    }
  }
  if (!done.empty()) {
    std::fprintf(stderr, "ferret-bench: %zu of %zu trials already in %s, running the other %zu\n",
                 jobs.size() - todo.size(), jobs.size(), results_file.c_str(), todo.size());
  }

  std::ofstream results(results_file, std::ios::app);
  std::mutex mu;
  std::atomic<std::size_t> next{0}, finished{0};
  std::atomic<int> errors{0};
  const auto start = Clock::now();
  auto worker = [&](int w) {
    ferret::client::ConnectionOptions c = connection;
    c.server = servers[static_cast<std::size_t>(w) % servers.size()];
    auto channel = ferret::client::MakeChannel(c);
    if (!channel.ok()) return;
    auto stub = ferret::v1::Ferret::NewStub(*channel);
    for (std::size_t i = next++; i < todo.size(); i = next++) {
      const Job& job = todo[i];
      ferret::client::RemoteEpisodeOptions o;
      ferret::client::PlannerKindFromName(job.planner, &o.planner);  // checked by --planners
      o.budget.set_seconds(budget_sims > 0 ? 0.0 : budget_seconds);
      o.budget.set_simulations(budget_sims);
      o.world_seed = seed + static_cast<std::uint64_t>(job.trial);
      o.session_seed = o.world_seed;
      o.labels = {{"bench", "ferret-bench"}, {"trial", std::to_string(job.trial)}};
      o.session.connection = c;
      o.sensor_frames = mode == "sensor";
      nlohmann::json r = {{"key", job.key},
                          {"scene", scenes[job.scene].name},
                          {"objects", scenes[job.scene].objects.size()},
                          {"planner", job.planner},
                          {"trial", job.trial},
                          {"budget", budget_tag},
                          {"server", c.server}};
      auto e = ferret::client::RemoteEpisode::Start(stub.get(), scenes[job.scene], o);
      absl::Status status = e.ok() ? (*e)->Run() : e.status();
      if (status.ok()) {
        const auto& x = (*e)->result();
        r["session_id"] = x.session_id;
        r["outcome"] = std::string(sim::ToString(x.outcome));
        r["steps"] = x.steps;
        r["discounted_reward"] = x.discounted_reward;
        r["planning_seconds_total"] = x.planning_seconds_total;
        r["update_seconds_total"] = x.update_seconds_total;
        r["queue_seconds_total"] = x.queue_seconds_total;
        r["perception_seconds_total"] = x.perception_seconds_total;
        r["step_seconds_total"] = x.step_seconds_total;
        r["fresh_simulations"] = x.fresh_simulations;
        r["replayed_histories"] = x.replayed_histories;
        grpc::ClientContext ctx;
        ferret::client::Authorize(c, &ctx);
        ferret::v1::CloseSessionRequest close;
        close.set_session_id(x.session_id);
        ferret::v1::Session closed;
        (void)stub->CloseSession(&ctx, close, &closed);
      } else {
        ++errors;
      }
      const std::size_t n = ++finished;
      const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
      const double eta = elapsed / static_cast<double>(n) * static_cast<double>(todo.size() - n);
      std::lock_guard lock(mu);
      if (status.ok()) {
        results << r.dump() << "\n" << std::flush;
        done[job.key] = r;
        std::fprintf(stderr, "[%zu/%zu] %s %s #%d: %s in %d steps, reward %.0f  (%s, ETA %s)\n", n,
                     todo.size(), scenes[job.scene].name.c_str(), job.planner.c_str(), job.trial,
                     r["outcome"].get<std::string>().c_str(), r["steps"].get<int>(),
                     r["discounted_reward"].get<double>(), Duration(elapsed).c_str(),
                     Duration(eta).c_str());
      } else {
        std::fprintf(stderr, "[%zu/%zu] %s %s #%d failed on %s: %s\n", n, todo.size(),
                     scenes[job.scene].name.c_str(), job.planner.c_str(), job.trial,
                     c.server.c_str(), std::string(status.message()).c_str());
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(concurrency));
  for (int w = 0; w < concurrency; ++w) pool.emplace_back(worker, w);
  for (auto& t : pool) t.join();

  // The report, over every trial of this configuration (resumed ones included).
  std::string md = fmt::format(
      "per-step budget: {}, {} trials per cell\n\n"
      "| scene | objects | planner | discounted reward (95% CI) | steps (95% CI) | success | "
      "planning s/step | queue s/step | perception s/step | overhead ms/step "
      "|\n|---|---|---|---|---|---|---|---|---|---|\n",
      budget_tag, trials);
  nlohmann::json report = nlohmann::json::array();
  // Per scene and planner, each trial's discounted reward (NaN: not finished).
  std::map<std::pair<std::string, std::string>, std::vector<double>> by_trial;
  for (const Job& j : jobs) {
    auto& v = by_trial[{scenes[j.scene].name, j.planner}];
    v.resize(static_cast<std::size_t>(trials), std::nan(""));
    auto it = done.find(j.key);
    if (it != done.end()) {
      v[static_cast<std::size_t>(j.trial)] = it->second["discounted_reward"].get<double>();
    }
  }
  for (const sim::Scene& scene : scenes) {
    for (const std::string& p : planners) {
      std::vector<double> reward, steps;
      double plan = 0, update = 0, queue = 0, perception = 0, step_s = 0;
      std::uint64_t fresh = 0, replayed = 0;
      int success = 0, n = 0;
      for (const Job& j : jobs) {
        if (scenes[j.scene].name != scene.name || j.planner != p) continue;
        auto it = done.find(j.key);
        if (it == done.end()) continue;
        const nlohmann::json& r = it->second;
        ++n;
        reward.push_back(r["discounted_reward"].get<double>());
        steps.push_back(r["steps"].get<double>());
        success += r["outcome"] == "found" ? 1 : 0;
        plan += r["planning_seconds_total"].get<double>();
        update += r.value("update_seconds_total", 0.0);
        queue += r["queue_seconds_total"].get<double>();
        perception += r.value("perception_seconds_total", 0.0);
        step_s += r["step_seconds_total"].get<double>();
        fresh += r["fresh_simulations"].get<std::uint64_t>();
        replayed += r["replayed_histories"].get<std::uint64_t>();
      }
      const auto rs = ferret::planner::MeanWithCi95(reward);
      const auto ss = ferret::planner::MeanWithCi95(steps);
      const double total_steps = std::max(1.0, ss.mean * n);
      const double rate = n > 0 ? static_cast<double>(success) / n : 0.0;
      md += fmt::format(
          "| {} | {} | {} | {:.1f} +- {:.1f} | {:.1f} +- {:.1f} | {:.0f} % | {:.3f} | {:.3f} | "
          "{:.3f} | {:.1f} |\n",
          scene.name, scene.objects.size(), p, rs.mean, rs.ci95, ss.mean, ss.ci95, 100.0 * rate,
          plan / total_steps, queue / total_steps, perception / total_steps,
          1e3 * (step_s - plan - update - queue - perception) / total_steps);
      report.push_back(
          {{"scene", scene.name},
           {"objects", scene.objects.size()},
           {"planner", p},
           {"trials", n},
           {"success_rate", rate},
           {"mean_discounted_reward", rs.mean},
           {"ci95_discounted_reward", rs.ci95},
           {"mean_steps", ss.mean},
           {"ci95_steps", ss.ci95},
           {"mean_planning_seconds", plan / total_steps},
           {"mean_update_seconds", update / total_steps},
           {"mean_queue_seconds", queue / total_steps},
           {"mean_perception_seconds", perception / total_steps},
           {"mean_overhead_seconds", (step_s - plan - update - queue - perception) / total_steps},
           {"replayed_simulation_share",
            fresh + replayed > 0 ? static_cast<double>(replayed) / (fresh + replayed) : 0.0},
           {"replayed_histories", replayed},
           {"fresh_simulations", fresh}});
    }
  }
  if (!baseline.empty()) {
    md += ferret::planner::bench::PairedTableHeader(baseline);
    std::size_t row = 0;
    for (const sim::Scene& scene : scenes) {
      const std::vector<double>& theirs = by_trial[{scene.name, baseline}];
      for (const std::string& p : planners) {
        nlohmann::json& entry = report[row++];
        if (p == baseline) continue;
        const ferret::planner::PairedDifference d =
            ferret::planner::Paired(by_trial[{scene.name, p}], theirs);
        md += ferret::planner::bench::PairedTableRow(scene.name, p, d);
        entry["paired"] = ferret::planner::bench::PairedJson(baseline, d);
      }
    }
  }
  std::printf("%s", md.c_str());
  if (!markdown_file.empty()) std::ofstream(markdown_file) << md;
  if (!json_file.empty()) std::ofstream(json_file) << report.dump(2) << "\n";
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
  return errors.load() == 0 ? 0 : 1;
}
