#include "planner/bench/search_trials.h"

#include <atomic>
#include <cstdio>
#include <mutex>
#include <thread>

#include <fmt/format.h>

#include "sim/measurement_world.h"

namespace ferret::planner::bench {

namespace os = object_search;

SearchTrials RunSearchTrials(const SearchRun& run) {
  SearchTrials out;
  for (int s = 0; s < static_cast<int>(run.scenes.size()); ++s) {
    for (int p = 0; p < static_cast<int>(run.planners.size()); ++p) {
      for (int t = 0; t < run.trials; ++t) out.work.push_back({s, p, t});
    }
  }
  out.results.resize(out.work.size());
  out.errors.resize(out.work.size());
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0};
  std::mutex print;
  auto worker = [&] {
    for (std::size_t i = next++; i < out.work.size(); i = next++) {
      const SearchJob& j = out.work[i];
      os::SessionOptions o = run.base;
      o.planner = run.planners[static_cast<std::size_t>(j.planner)];
      sim::EpisodeTrace tracer;
      if (run.trace) {
        tracer = [&](const os::SessionStep& st, const os::SearchSession& session) {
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
      const sim::Scene& scene = run.scenes[static_cast<std::size_t>(j.scene)];
      auto r = sim::RunSearchEpisode(scene, o, sim::WorldOptions{}, run.budget,
                                     run.seed + static_cast<std::uint64_t>(j.trial), tracer);
      if (r.ok()) {
        out.results[i] = *r;
      } else {
        out.errors[i] = std::string(r.status().message());
      }
      const int d = ++done;
      if (run.progress) {
        std::lock_guard lock(print);
        std::fprintf(stderr, "  %d/%zu %s %s trial %d: %s, %d steps, %.1f\n", d, out.work.size(),
                     scene.name.c_str(), std::string(os::ToString(o.planner)).c_str(), j.trial,
                     out.errors[i].empty()
                         ? std::string(sim::ToString(out.results[i].outcome)).c_str()
                         : out.errors[i].c_str(),
                     out.results[i].steps, out.results[i].discounted_reward);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < run.jobs; ++k) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  return out;
}

}  // namespace ferret::planner::bench
