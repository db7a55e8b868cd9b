#include "client/bench/bench_report.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

#include <fmt/format.h>

#include "planner/bench/paired_report.h"
#include "planner/stats.h"

namespace ferret::client::bench {

BenchReport MakeReport(const BenchRun& run, const std::vector<Job>& jobs,
                       const std::map<std::string, nlohmann::json>& done,
                       const std::string& baseline) {
  BenchReport out;
  std::string& md = out.markdown;
  nlohmann::json& report = out.json;
  md = fmt::format(
      "per-step budget: {}, {} trials per cell\n\n"
      "| scene | objects | planner | discounted reward (95% CI) | steps (95% CI) | success | "
      "planning s/step | queue s/step | perception s/step | overhead ms/step "
      "|\n|---|---|---|---|---|---|---|---|---|---|\n",
      run.budget_tag, run.trials);
  // Per scene and planner, each trial's discounted reward (NaN: not finished).
  std::map<std::pair<std::string, std::string>, std::vector<double>> by_trial;
  for (const Job& j : jobs) {
    auto& v = by_trial[{run.scenes[j.scene].name, j.planner}];
    v.resize(static_cast<std::size_t>(run.trials), std::nan(""));
    auto it = done.find(j.key);
    if (it != done.end()) {
      v[static_cast<std::size_t>(j.trial)] = it->second["discounted_reward"].get<double>();
    }
  }
  for (const sim::Scene& scene : run.scenes) {
    for (const std::string& p : run.planners) {
      std::vector<double> reward, steps;
      double plan = 0, update = 0, queue = 0, perception = 0, step_s = 0;
      std::uint64_t fresh = 0, replayed = 0;
      int success = 0, n = 0;
      for (const Job& j : jobs) {
        if (run.scenes[j.scene].name != scene.name || j.planner != p) continue;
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
      const auto rs = planner::MeanWithCi95(reward);
      const auto ss = planner::MeanWithCi95(steps);
      const double total_steps = std::max(1.0, ss.mean * n);
      const double rate = n > 0 ? static_cast<double>(success) / n : 0.0;
      md += fmt::format(
          "| {} | {} | {} | {:.1f} +- {:.1f} | {:.1f} +- {:.1f} | {:.0f} % | {:.3f} | {:.3f} | "
          "{:.3f} | {:.1f} |\n",
          scene.name, scene.objects.size(), p, rs.mean, rs.ci95, ss.mean, ss.ci95, 100.0 * rate,
          plan / total_steps, queue / total_steps, perception / total_steps,
          1e3 * (step_s - plan - update - queue - perception) / total_steps);
      nlohmann::json row = planner::bench::OutcomeJson(scene.name, p, n, rate, rs, ss);
      row.update(
          {{"objects", scene.objects.size()},
           {"mean_planning_seconds", plan / total_steps},
           {"mean_update_seconds", update / total_steps},
           {"mean_queue_seconds", queue / total_steps},
           {"mean_perception_seconds", perception / total_steps},
           {"mean_overhead_seconds", (step_s - plan - update - queue - perception) / total_steps},
           {"replayed_simulation_share",
            fresh + replayed > 0 ? static_cast<double>(replayed) / (fresh + replayed) : 0.0},
           {"replayed_histories", replayed},
           {"fresh_simulations", fresh}});
      report.push_back(std::move(row));
    }
  }
  if (!baseline.empty()) {
    md += planner::bench::PairedTableHeader(baseline);
    std::size_t row = 0;
    for (const sim::Scene& scene : run.scenes) {
      const std::vector<double>& theirs = by_trial[{scene.name, baseline}];
      for (const std::string& p : run.planners) {
        nlohmann::json& entry = report[row++];
        if (p == baseline) continue;
        const planner::PairedDifference d = planner::Paired(by_trial[{scene.name, p}], theirs);
        md += planner::bench::PairedTableRow(scene.name, p, d);
        entry["paired"] = planner::bench::PairedJson(baseline, d);
      }
    }
  }
  return out;
}

}  // namespace ferret::client::bench
