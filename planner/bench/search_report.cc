#include "planner/bench/search_report.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "planner/bench/paired_report.h"
#include "planner/stats.h"
#include "sim/measurement_world.h"

namespace ferret::planner::bench {

SearchReport MakeSearchReport(const SearchRun& run, const SearchTrials& trials, int baseline) {
  SearchReport out;
  std::string& md = out.markdown;
  nlohmann::json& json = out.json;
  md += fmt::format("per-step budget: {}\n\n",
                    run.budget.seconds > 0 ? fmt::format("{} s", run.budget.seconds)
                                           : fmt::format("{} simulations", run.budget.simulations));
  md +=
      "| scene | planner | discounted reward (95% CI) | steps (95% CI) | success |\n"
      "|---|---|---|---|---|\n";
  const std::vector<SearchJob>& work = trials.work;
  // Per scene and planner, the discounted reward of each trial (NaN where it failed).
  const auto np = static_cast<int>(run.planners.size());
  std::vector<std::vector<double>> by_trial(
      run.scenes.size() * run.planners.size(),
      std::vector<double>(static_cast<std::size_t>(run.trials), std::nan("")));
  for (std::size_t i = 0; i < work.size(); ++i) {
    if (!trials.errors[i].empty()) continue;
    by_trial[static_cast<std::size_t>(work[i].scene * np + work[i].planner)]
            [static_cast<std::size_t>(work[i].trial)] = trials.results[i].discounted_reward;
  }
  // Per planner, for the summary: each scene's mean steps, and all trials' outcomes.
  std::vector<std::vector<double>> scene_steps(run.planners.size());
  std::vector<int> found(run.planners.size(), 0), ran(run.planners.size(), 0);
  for (int s = 0; s < static_cast<int>(run.scenes.size()); ++s) {
    const sim::Scene& scene = run.scenes[static_cast<std::size_t>(s)];
    for (int p = 0; p < np; ++p) {
      std::vector<double> reward, steps;
      double plan_s = 0, replay_s = 0;
      std::uint64_t fresh = 0, replayed = 0;
      int success = 0, n = 0;
      for (std::size_t i = 0; i < work.size(); ++i) {
        if (work[i].scene != s || work[i].planner != p) continue;
        if (!trials.errors[i].empty()) {
          ++out.failures;
          out.failure_lines += "ferret-searchbench: trial failed: " + trials.errors[i] + "\n";
          continue;
        }
        const sim::SearchEpisodeResult& r = trials.results[i];
        ++n;
        reward.push_back(r.discounted_reward);
        steps.push_back(r.steps);
        success += r.outcome == sim::EpisodeOutcome::kFound ? 1 : 0;
        plan_s += r.planning_seconds;
        replay_s += r.replay_seconds;
        fresh += r.fresh_simulations;
        replayed += r.replayed_histories;
      }
      const MeanCi rs = MeanWithCi95(reward), ss = MeanWithCi95(steps);
      if (n > 0) scene_steps[static_cast<std::size_t>(p)].push_back(ss.mean);
      found[static_cast<std::size_t>(p)] += success;
      ran[static_cast<std::size_t>(p)] += n;
      const std::string planner(object_search::ToString(run.planners[static_cast<std::size_t>(p)]));
      const double rate = n > 0 ? static_cast<double>(success) / n : 0.0;
      md += fmt::format("| {} | {} | {:.1f} +- {:.1f} | {:.1f} +- {:.1f} | {:.0f} % |\n",
                        scene.name, planner, rs.mean, rs.ci95, ss.mean, ss.ci95, 100.0 * rate);
      const double total_steps = std::max(1.0, ss.mean * n);
      nlohmann::json row = OutcomeJson(scene.name, planner, n, rate, rs, ss);
      row.update({{"mean_planning_seconds", plan_s / total_steps},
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
      json.push_back(std::move(row));
      nlohmann::json& entry = json.back();
      entry["discounted_rewards"] = nlohmann::json::array();
      for (double v : by_trial[static_cast<std::size_t>(s * np + p)]) {
        entry["discounted_rewards"].push_back(std::isnan(v) ? nlohmann::json(nullptr)
                                                            : nlohmann::json(v));
      }
    }
  }
  // Per planner, for the summary: every paired trial's difference, and the scenes whose own
  // interval lies above or below zero.
  std::vector<std::vector<double>> all_mine(run.planners.size()), all_theirs(run.planners.size());
  std::vector<int> scenes_better(run.planners.size(), 0), scenes_worse(run.planners.size(), 0);
  const std::string base_name =
      baseline >= 0
          ? std::string(object_search::ToString(run.planners[static_cast<std::size_t>(baseline)]))
          : std::string();
  if (baseline >= 0) {
    md += PairedTableHeader(base_name);
    for (int s = 0; s < static_cast<int>(run.scenes.size()); ++s) {
      const auto& theirs = by_trial[static_cast<std::size_t>(s * np + baseline)];
      for (int p = 0; p < np; ++p) {
        if (p == baseline) continue;
        const auto& mine = by_trial[static_cast<std::size_t>(s * np + p)];
        const PairedDifference d = Paired(mine, theirs);
        const auto pp = static_cast<std::size_t>(p);
        all_mine[pp].insert(all_mine[pp].end(), mine.begin(), mine.end());
        all_theirs[pp].insert(all_theirs[pp].end(), theirs.begin(), theirs.end());
        if (d.trials > 1 && d.difference.mean - d.difference.ci95 > 0) ++scenes_better[pp];
        if (d.trials > 1 && d.difference.mean + d.difference.ci95 < 0) ++scenes_worse[pp];
        md += PairedTableRow(run.scenes[static_cast<std::size_t>(s)].name,
                             object_search::ToString(run.planners[static_cast<std::size_t>(p)]), d);
        json[static_cast<std::size_t>(s * np + p)]["paired"] = PairedJson(base_name, d);
      }
    }
  }
  std::string& sum = out.summary;
  sum += fmt::format(
      "\nsummary over {} scenes{}\n\n| planner | mean steps | success |{}\n", run.scenes.size(),
      baseline >= 0 ? fmt::format(", paired with {} over all trials", base_name) : std::string(),
      baseline >= 0 ? " difference (95% CI) | scenes better / worse |" : "");
  sum += baseline >= 0 ? "|---|---|---|---|---|\n" : "|---|---|---|\n";
  for (int p = 0; p < np; ++p) {
    const auto pp = static_cast<std::size_t>(p);
    const double steps = MeanWithCi95(scene_steps[pp]).mean;
    const double rate = ran[pp] > 0 ? static_cast<double>(found[pp]) / ran[pp] : 0.0;
    const std::string name(object_search::ToString(run.planners[pp]));
    sum += fmt::format("| {} | {:.1f} | {:.1f} % |", name, steps, 100.0 * rate);
    if (baseline >= 0 && p != baseline) {
      const PairedDifference d = Paired(all_mine[pp], all_theirs[pp]);
      sum += fmt::format(" {:+.1f} +- {:.1f} | {} / {} |", d.difference.mean, d.difference.ci95,
                         scenes_better[pp], scenes_worse[pp]);
    } else if (baseline >= 0) {
      sum += " (baseline) | |";
    }
    sum += "\n";
  }
  md += sum;
  return out;
}

}  // namespace ferret::planner::bench
