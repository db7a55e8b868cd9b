// ferret-loadbench: many simulated robots stepping concurrently against one ferretd, for the
// server's own figures: steps per second, step latency (queue wait included), server overhead
// per step beyond the domain step (round trip minus the belief update, replay and search the
// planning budget covers, queue wait and, for sensor frames, perception: validation,
// conversion, persistence, transport), the belief update apart and with it, and resident
// memory per session. `--mode sensor` renders 640x480 frames (the rendering is client work,
// outside the round trip).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "client/connection.h"
#include "client/sim/remote_episode.h"
#include "sim/scene_yaml.h"

namespace {

namespace sim = ferret::sim;
using Clock = std::chrono::steady_clock;

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)));
  return v[std::min(i, v.size() - 1)];
}

struct Sample {
  double latency = 0.0;
  // What the server adds to the domain step: latency - queue - perception - (belief update +
  // replay + search), all as the server reports them.
  double overhead = 0.0;
  double update = 0.0;  // belief update and replay, before the search (inside the budget)
  double queue = 0.0;
  double perception = 0.0;
  double started = 0.0;  // seconds into the run the step was sent
  bool first = false;    // the first step of its session (a fresh session's first frame)
};

}  // namespace

int main(int argc, char** argv) {
  ferret::client::ConnectionOptions connection =
      ferret::client::ConnectionOptions::FromEnvironment();
  CLI::App app{"ferret-loadbench: concurrent simulated robots against one ferretd"};
  std::string scene_file = std::string(FERRET_SOURCE_DIR) + "/scenes/table_4.yaml";
  int sessions = 64;
  double budget_seconds = 0.05, duration = 30.0, settle_seconds = 5.0;
  bool json = false, quick = false;
  std::string mode = "measurement";
  app.add_option("--server", connection.server, "ferretd HOST:PORT (env FERRET_SERVER)");
  app.add_option("--token", connection.token, "bearer token (env FERRET_TOKEN)");
  app.add_option("--scene", scene_file, "scene every robot searches (episodes repeat)");
  app.add_option("--sessions", sessions, "concurrent sessions")->check(CLI::Range(1, 4096));
  app.add_option("--budget-seconds", budget_seconds, "planning seconds per step");
  app.add_option("--duration", duration, "seconds to run");
  app.add_option("--settle-seconds", settle_seconds,
                 "seconds to wait after the last session closed before reading the server's "
                 "RSS again (it gives free memory back a second after the last close)")
      ->check(CLI::Range(0.0, 600.0));
  double warmup_seconds = 0.0;
  app.add_option("--warmup-seconds", warmup_seconds,
                 "steps sent in the run's first seconds are run but left out of the step "
                 "figures (every robot's first frame at once: cold caches, fresh pages)")
      ->check(CLI::Range(0.0, 600.0));
  app.add_option("--mode", mode,
                 "measurement | sensor (rendered 640x480 frames; perception in the server, "
                 "reported apart from the overhead)")
      ->check(CLI::IsMember({"measurement", "sensor"}));
  std::string frames = "cloud";
  app.add_option("--frames", frames,
                 "cloud | depth: sensor frames carry the organized cloud (3.7 MB) or a 16-bit "
                 "depth image (0.6 MB) the server back-projects")
      ->check(CLI::IsMember({"cloud", "depth"}));
  double action_seconds = 0.0;
  app.add_option("--action-seconds", action_seconds,
                 "seconds each robot spends executing an action before it observes again (0: "
                 "at once, the worst case for what the server does between steps)")
      ->check(CLI::Range(0.0, 60.0));
  app.add_flag("--json", json, "print one JSON object");
  app.add_flag("--quick", quick, "4 sessions for 3 s (a smoke run)");
  CLI11_PARSE(app, argc, argv);
  if (quick) {
    sessions = std::min(sessions, 4);
    duration = 3.0;
    settle_seconds = std::min(settle_seconds, 1.5);
  }
  auto scene = sim::LoadSceneFile(scene_file);
  if (!scene.ok()) {
    std::fprintf(stderr, "ferret-loadbench: %s\n", std::string(scene.status().message()).c_str());
    return 2;
  }
  auto channel = ferret::client::MakeChannel(connection);
  if (!channel.ok()) return 2;
  auto stats_stub = ferret::v1::Ferret::NewStub(*channel);
  auto server_rss = [&]() -> std::uint64_t {
    grpc::ClientContext ctx;
    ferret::client::Authorize(connection, &ctx);
    ferret::v1::ServerStats stats;
    return stats_stub->GetServerStats(&ctx, {}, &stats).ok() ? stats.resident_bytes() : 0;
  };
  const std::uint64_t rss_before = server_rss();
  if (rss_before == 0) {
    std::fprintf(stderr, "ferret-loadbench: no ferretd at %s\n", connection.server.c_str());
    return 1;
  }

  std::mutex mu;
  std::vector<Sample> samples;
  std::atomic<int> errors{0}, episodes{0};
  std::string first_error;
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration<double>(duration);
  std::vector<std::thread> robots;
  robots.reserve(static_cast<std::size_t>(sessions));
  for (int i = 0; i < sessions; ++i) {
    robots.emplace_back([&, i] {
      // One channel per robot, as separate robots would have.
      auto ch = ferret::client::MakeChannel(connection);
      auto stub = ferret::v1::Ferret::NewStub(*ch);
      std::uint64_t seed = static_cast<std::uint64_t>(i) * 1000 + 1;
      while (Clock::now() < end) {
        ferret::client::RemoteEpisodeOptions o;
        o.budget.set_seconds(budget_seconds);
        o.world_seed = seed++;
        o.sensor_frames = mode == "sensor";
        o.frame_geometry = ferret::client::FrameGeometryFromName(frames);
        o.session.connection = connection;
        auto e = ferret::client::RemoteEpisode::Start(stub.get(), *scene, o);
        if (!e.ok()) {
          std::lock_guard lock(mu);
          if (first_error.empty()) first_error = std::string(e.status().message());
          ++errors;
          return;
        }
        for (int step = 0; Clock::now() < end; ++step) {
          absl::StatusOr<bool> more = (*e)->Advance();
          if (!more.ok()) {
            std::lock_guard lock(mu);
            if (first_error.empty()) first_error = std::string(more.status().message());
            ++errors;
            break;
          }
          const auto& st = (*e)->last_reply().stats();
          const double latency = (*e)->last_step_seconds();
          const double started =
              std::chrono::duration<double>(Clock::now() - start).count() - latency;
          {
            std::lock_guard lock(mu);
            const double update = st.belief_update_seconds() + st.replay_seconds();
            // Waiting for a planning worker or a perception thread is queueing.
            const double queue = st.queue_seconds() + st.perception_queue_seconds();
            samples.push_back(
                {latency,
                 latency - st.planning_seconds() - update - queue - st.perception_seconds(), update,
                 queue, st.perception_seconds(), started, step == 0});
          }
          if (!*more) {
            ++episodes;
            break;
          }
          // A real robot moves its base, lift or head, or picks, before its next frame.
          if (action_seconds > 0.0) {
            std::this_thread::sleep_for(std::chrono::duration<double>(action_seconds));
          }
        }
        grpc::ClientContext ctx;
        ferret::client::Authorize(connection, &ctx);
        ferret::client::RouteTo((*e)->result().session_id, &ctx);
        ferret::v1::CloseSessionRequest close;
        close.set_session_id((*e)->result().session_id);
        ferret::v1::Session closed;
        (void)stub->CloseSession(&ctx, close, &closed);
      }
    });
  }
  // Read every 0.5 s: the peak, and (after the warm-up) the steady state, their median.
  std::uint64_t rss_peak = rss_before;
  std::vector<double> rss_steady;
  while (Clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    const std::uint64_t rss = server_rss();
    rss_peak = std::max(rss_peak, rss);
    if (std::chrono::duration<double>(Clock::now() - start).count() >= warmup_seconds) {
      rss_steady.push_back(static_cast<double>(rss));
    }
  }
  for (auto& t : robots) t.join();
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  // Every session is closed now (each robot closes its last one before it ends).
  std::this_thread::sleep_for(std::chrono::duration<double>(settle_seconds));
  const std::uint64_t rss_after = server_rss();
  const double after_ratio =
      static_cast<double>(rss_after) / static_cast<double>(std::max<std::uint64_t>(rss_before, 1));

  std::vector<double> latency, overhead, update, with_update, queue, perception;
  std::vector<double> overhead_first, overhead_later;  // sessions' first steps, the others
  std::size_t warmup_steps = 0;
  for (const Sample& s : samples) {
    if (s.started < warmup_seconds) {
      ++warmup_steps;
      continue;
    }
    latency.push_back(s.latency);
    overhead.push_back(s.overhead);
    (s.first ? overhead_first : overhead_later).push_back(s.overhead);
    update.push_back(s.update);
    with_update.push_back(s.overhead + s.update);
    queue.push_back(s.queue);
    perception.push_back(s.perception);
  }
  const double per_session_mb =
      static_cast<double>(rss_peak - rss_before) / sessions / (1024.0 * 1024.0);
  const double steady_mb = Quantile(rss_steady, 0.5) / 1048576.0;
  const double steady_per_session_mb =
      rss_steady.empty() ? 0.0
                         : (steady_mb - static_cast<double>(rss_before) / 1048576.0) / sessions;
  nlohmann::json j = {{"mode", mode},
                      {"frames", frames},
                      {"sessions", sessions},
                      {"budget_seconds", budget_seconds},
                      {"action_seconds", action_seconds},
                      {"seconds", elapsed},
                      {"steps", samples.size() - warmup_steps},
                      {"warmup_seconds", warmup_seconds},
                      {"warmup_steps", warmup_steps},
                      {"episodes", episodes.load()},
                      {"errors", errors.load()},
                      {"steps_per_second", static_cast<double>(samples.size()) / elapsed},
                      {"latency_p50_ms", 1e3 * Quantile(latency, 0.5)},
                      {"latency_p99_ms", 1e3 * Quantile(latency, 0.99)},
                      {"queue_p50_ms", 1e3 * Quantile(queue, 0.5)},
                      {"queue_p99_ms", 1e3 * Quantile(queue, 0.99)},
                      {"overhead_p50_ms", 1e3 * Quantile(overhead, 0.5)},
                      {"overhead_p99_ms", 1e3 * Quantile(overhead, 0.99)},
                      {"first_steps", overhead_first.size()},
                      {"overhead_first_steps_p50_ms", 1e3 * Quantile(overhead_first, 0.5)},
                      {"overhead_first_steps_p99_ms", 1e3 * Quantile(overhead_first, 0.99)},
                      {"overhead_later_steps_p50_ms", 1e3 * Quantile(overhead_later, 0.5)},
                      {"overhead_later_steps_p99_ms", 1e3 * Quantile(overhead_later, 0.99)},
                      {"update_p50_ms", 1e3 * Quantile(update, 0.5)},
                      {"update_p99_ms", 1e3 * Quantile(update, 0.99)},
                      {"overhead_with_update_p50_ms", 1e3 * Quantile(with_update, 0.5)},
                      {"overhead_with_update_p99_ms", 1e3 * Quantile(with_update, 0.99)},
                      {"perception_p50_ms", 1e3 * Quantile(perception, 0.5)},
                      {"perception_p99_ms", 1e3 * Quantile(perception, 0.99)},
                      {"server_rss_before_mb", static_cast<double>(rss_before) / 1048576.0},
                      {"server_rss_peak_mb", static_cast<double>(rss_peak) / 1048576.0},
                      {"rss_per_session_mb", per_session_mb},
                      {"server_rss_steady_mb", steady_mb},
                      {"rss_steady_per_session_mb", steady_per_session_mb},
                      {"server_rss_after_mb", static_cast<double>(rss_after) / 1048576.0},
                      {"server_rss_after_ratio", after_ratio},
                      {"settle_seconds", settle_seconds}};
  if (!first_error.empty()) j["first_error"] = first_error;
  if (json) {
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf(
        "%d sessions (%s, %s frames), %.3f s budget, %.1f s per action, %.1f s: %zu steps (%.1f "
        "steps/s), %d episodes, %d errors; figures below without the %zu steps sent in the first "
        "%.1f s\n"
        "step latency p50 %.1f ms  p99 %.1f ms (queue wait p50 %.1f ms, p99 %.1f ms)\n"
        "server overhead beyond the domain step (queue and perception apart): p50 %.2f ms  p99 "
        "%.2f ms (sessions' %zu first steps p50 %.2f / p99 %.2f ms, the later steps p50 %.2f / "
        "p99 %.2f ms)\n"
        "belief update + replay before the search (inside the budget): p50 %.2f ms  p99 %.2f ms; "
        "overhead with it: p50 %.2f ms  p99 %.2f ms\n"
        "perception p50 %.1f ms  p99 %.1f ms\n"
        "server RSS %.0f MB -> peak %.0f MB: %.1f MB per session (steady, the median after the "
        "warm-up: %.0f MB, %.1f per session); %.0f MB (%.3f of the start) %.1f s after the last "
        "close\n",
        sessions, mode.c_str(), frames.c_str(), budget_seconds, action_seconds, elapsed,
        samples.size(), static_cast<double>(samples.size()) / elapsed, episodes.load(),
        errors.load(), warmup_steps, warmup_seconds, 1e3 * Quantile(latency, 0.5),
        1e3 * Quantile(latency, 0.99), 1e3 * Quantile(queue, 0.5), 1e3 * Quantile(queue, 0.99),
        1e3 * Quantile(overhead, 0.5), 1e3 * Quantile(overhead, 0.99), overhead_first.size(),
        1e3 * Quantile(overhead_first, 0.5), 1e3 * Quantile(overhead_first, 0.99),
        1e3 * Quantile(overhead_later, 0.5), 1e3 * Quantile(overhead_later, 0.99),
        1e3 * Quantile(update, 0.5), 1e3 * Quantile(update, 0.99), 1e3 * Quantile(with_update, 0.5),
        1e3 * Quantile(with_update, 0.99), 1e3 * Quantile(perception, 0.5),
        1e3 * Quantile(perception, 0.99), static_cast<double>(rss_before) / 1048576.0,
        static_cast<double>(rss_peak) / 1048576.0, per_session_mb, steady_mb, steady_per_session_mb,
        static_cast<double>(rss_after) / 1048576.0, after_ratio, settle_seconds);
    if (!first_error.empty()) std::printf("first error: %s\n", first_error.c_str());
  }
  return errors.load() == 0 ? 0 : 1;
}
