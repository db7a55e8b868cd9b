#include "client/bench/bench_trials.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <thread>
#include <utility>

#include <fmt/format.h>

#include "client/convert/scene_convert.h"
#include "client/sim/remote_episode.h"
#include "sim/measurement_world.h"

namespace ferret::client::bench {
namespace {

using Clock = std::chrono::steady_clock;

std::string Duration(double s) {
  const auto t = static_cast<int>(std::lround(s));
  return t >= 3600 ? fmt::format("{}h{:02}m", t / 3600, t / 60 % 60)
                   : fmt::format("{}m{:02}s", t / 60, t % 60);
}

}  // namespace

std::vector<Job> AllJobs(const BenchRun& run) {
  std::vector<Job> jobs;
  for (std::size_t s = 0; s < run.scenes.size(); ++s) {
    for (const std::string& p : run.planners) {
      for (int t = 0; t < run.trials; ++t) {
        jobs.push_back(
            {s, p, t,
             fmt::format("{}|{}|{}|{}|{}", run.scenes[s].name, p, t, run.budget_tag, run.seed)});
      }
    }
  }
  return jobs;
}

std::map<std::string, nlohmann::json> LoadFinishedTrials(const std::string& results_file) {
  std::map<std::string, nlohmann::json> done;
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
  return done;
}

int RunTrials(const BenchRun& run, const std::vector<Job>& todo, int concurrency,
              const std::string& results_file, std::map<std::string, nlohmann::json>& done) {
  std::ofstream results(results_file, std::ios::app);
  std::mutex mu;  // results, done and stderr
  std::atomic<std::size_t> next{0}, finished{0};
  std::atomic<int> errors{0};
  const auto start = Clock::now();
  auto worker = [&](int w) {
    ConnectionOptions c = run.connection;
    c.server = run.servers[static_cast<std::size_t>(w) % run.servers.size()];
    auto channel = MakeChannel(c);
    if (!channel.ok()) return;
    auto stub = v1::Ferret::NewStub(*channel);
    for (std::size_t i = next++; i < todo.size(); i = next++) {
      const Job& job = todo[i];
      const sim::Scene& scene = run.scenes[job.scene];
      RemoteEpisodeOptions o;
      PlannerKindFromName(job.planner, &o.planner);  // checked by --planners
      o.budget.set_seconds(run.budget_sims > 0 ? 0.0 : run.budget_seconds);
      o.budget.set_simulations(run.budget_sims);
      o.world_seed = run.seed + static_cast<std::uint64_t>(job.trial);
      o.session_seed = o.world_seed;
      o.labels = {{"bench", "ferret-bench"}, {"trial", std::to_string(job.trial)}};
      o.session.connection = c;
      o.sensor_frames = run.sensor_frames;
      o.frame_geometry = run.frame_geometry;
      nlohmann::json r = {
          {"key", job.key},         {"scene", scene.name}, {"objects", scene.objects.size()},
          {"planner", job.planner}, {"trial", job.trial},  {"budget", run.budget_tag},
          {"server", c.server}};
      auto e = RemoteEpisode::Start(stub.get(), scene, o);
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
        r["actions"] = x.actions;
        grpc::ClientContext ctx;
        Authorize(c, &ctx);
        RouteTo(x.session_id, &ctx);
        v1::CloseSessionRequest close;
        close.set_session_id(x.session_id);
        v1::Session closed;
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
                     todo.size(), scene.name.c_str(), job.planner.c_str(), job.trial,
                     r["outcome"].get<std::string>().c_str(), r["steps"].get<int>(),
                     r["discounted_reward"].get<double>(), Duration(elapsed).c_str(),
                     Duration(eta).c_str());
      } else {
        std::fprintf(stderr, "[%zu/%zu] %s %s #%d failed on %s: %s\n", n, todo.size(),
                     scene.name.c_str(), job.planner.c_str(), job.trial, c.server.c_str(),
                     std::string(status.message()).c_str());
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(concurrency));
  for (int w = 0; w < concurrency; ++w) pool.emplace_back(worker, w);
  for (auto& t : pool) t.join();
  return errors.load();
}

}  // namespace ferret::client::bench
