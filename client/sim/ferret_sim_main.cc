// ferret-sim: a simulated robot running one search episode of a scene against a ferretd.
// Prints one line per step and the outcome; with --json the last line is one JSON object.
#include <cstdio>
#include <fstream>
#include <optional>
#include <string>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "client/cli/render.h"
#include "client/connection.h"
#include "client/convert/scene_convert.h"
#include "client/sim/recording.h"
#include "client/sim/remote_episode.h"
#include "client/sim/replay.h"
#include "planner/object_search/planner_variant.h"
#include "sim/scene_yaml.h"

namespace {

namespace os = ferret::planner::object_search;
namespace sim = ferret::sim;

int Fail(const std::string& message, int code = 1) {
  std::fprintf(stderr, "ferret-sim: %s\n", message.c_str());
  return code;
}

// --replay DIR: each frame of the recording through a new session (replay.h), one line per
// frame, and with --json one object at the end.
int Replay(const ferret::client::ConnectionOptions& connection, const std::string& dir,
           const std::string& planner, double budget_seconds, std::uint64_t budget_sims,
           std::uint64_t seed, bool json, bool quiet) {
  auto recording = ferret::client::LoadRecording(dir);
  if (!recording.ok()) return Fail(std::string(recording.status().message()), 2);
  auto channel = ferret::client::MakeChannel(connection);
  if (!channel.ok()) return Fail(std::string(channel.status().message()), 2);
  auto stub = ferret::v1::Ferret::NewStub(*channel);
  ferret::client::ReplayOptions options;
  ferret::client::PlannerKindFromName(planner, &options.planner);
  options.budget.set_seconds(budget_seconds);
  options.budget.set_simulations(budget_sims);
  if (budget_seconds == 0.0 && budget_sims == 0) options.budget.set_seconds(1.0);
  options.session_seed = seed;
  options.session.connection = connection;
  nlohmann::json frames = nlohmann::json::array();
  std::string session_id;
  const absl::Status status = ferret::client::ReplayRecording(
      stub.get(), *recording, options,
      [&](int k, const ferret::v1::StepReply& r) {
        const auto& st = r.stats();
        if (!quiet) {
          std::printf(
              "frame %2d  objects %2u (+%u new)  best p %.2f  perception %.0f ms  "
              "planner: %s\n",
              k + 1, r.belief().objects(), st.new_objects(), r.belief().best_target_probability(),
              st.perception_seconds() * 1000.0,
              ferret::client::cli::DescribeAction(r.action()).c_str());
          std::fflush(stdout);
        }
        frames.push_back({{"frame", k + 1},
                          {"objects", r.belief().objects()},
                          {"new_objects", st.new_objects()},
                          {"best_p", r.belief().best_target_probability()},
                          {"perception_seconds", st.perception_seconds()},
                          {"planning_seconds", st.planning_seconds()},
                          {"action", ferret::client::cli::DescribeAction(r.action())}});
      },
      &session_id);
  if (!status.ok()) {
    std::fprintf(stderr, "ferret-sim: replay of %s: %s\n", dir.c_str(),
                 std::string(status.message()).c_str());
  }
  if (json) {
    nlohmann::json j = {{"recording", dir},
                        {"session_id", session_id},
                        {"frames_recorded", recording->frames.size()},
                        {"frames", frames}};
    if (!status.ok()) j["error"] = std::string(status.message());
    std::printf("%s\n", j.dump().c_str());
  }
  return status.ok() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  ferret::client::ConnectionOptions connection =
      ferret::client::ConnectionOptions::FromEnvironment();
  CLI::App app{"ferret-sim: a simulated robot searching a scene through ferretd"};
  std::string scene_file, mode = "measurement", planner = "gpomcp", png_file;
  double budget_seconds = 0.0, localization_sd = 0.02, localization_yaw_sd = 0.02;
  std::uint64_t budget_sims = 0, seed = 1;
  bool json = false, keep_open = false, quiet = false;
  app.add_option("--server", connection.server, "ferretd HOST:PORT (env FERRET_SERVER)");
  app.add_option("--token", connection.token, "bearer token (env FERRET_TOKEN)");
  app.add_option("--tls-ca", connection.tls_ca, "CA of the server's certificate (PEM)");
  std::string record_dir, replay_dir;
  app.add_option("--record", record_dir,
                 "sensor mode: write every frame sent to DIR as a recording (PCD, PNG and "
                 "recording.json) for --replay");
  app.add_option("--replay", replay_dir,
                 "stream the recording in DIR through a new session frame by frame and print "
                 "what perception found and what the planner answered (no --scene)");
  auto* scene_option = app.add_option("--scene", scene_file, "scene YAML file");
  app.add_option("--mode", mode, "sensor | measurement")
      ->check(CLI::IsMember({"sensor", "measurement"}));
  std::string frames = "cloud";
  app.add_option("--frames", frames,
                 "cloud | depth: sensor frames carry the organized cloud or a 16-bit depth image")
      ->check(CLI::IsMember({"cloud", "depth"}));
  app.add_option("--planner", planner, os::PlannerVariantNames(" | "))
      ->check(CLI::IsMember(os::PlannerVariantNameList()));
  app.add_option("--budget-seconds", budget_seconds, "planning seconds per step (default 1)");
  app.add_option("--budget-sims", budget_sims, "simulations per step (instead of seconds)");
  app.add_option("--seed", seed, "seed of the world and of the session");
  app.add_option("--localization-sd", localization_sd,
                 "sensor mode: error (m, per axis) on the reported base pose (default 0.02)");
  app.add_option("--localization-yaw-sd", localization_yaw_sd,
                 "sensor mode: yaw error (rad) on the reported base pose (default 0.02)");
  std::string target_class;
  app.add_option("--target-class", target_class,
                 "send the target's class name (for a ferretd with --semantic-model)");
  app.add_option("--belief-png", png_file, "write the final belief picture as a PNG");
  std::string trace_file;
  app.add_option("--trace", trace_file,
                 "write each step's action and every object's P(target) as JSON "
                 "(scripts/plot-trace.py draws it)");
  app.add_flag("--json", json, "end with one JSON line");
  app.add_flag("--keep-open", keep_open, "leave the session open at the end (default: close)");
  app.add_flag("--quiet", quiet, "no per-step lines");
  CLI11_PARSE(app, argc, argv);
  if (!replay_dir.empty()) {
    return Replay(connection, replay_dir, planner, budget_seconds, budget_sims, seed, json, quiet);
  }
  if (!*scene_option) return Fail("--scene is required (or --replay DIR)", 2);
  if (!record_dir.empty() && mode != "sensor") return Fail("--record needs --mode sensor", 2);

  auto scene = sim::LoadSceneFile(scene_file);
  if (!scene.ok()) return Fail(std::string(scene.status().message()), 2);
  auto channel = ferret::client::MakeChannel(connection);
  if (!channel.ok()) return Fail(std::string(channel.status().message()), 2);
  auto stub = ferret::v1::Ferret::NewStub(*channel);

  ferret::client::RemoteEpisodeOptions options;
  ferret::client::PlannerKindFromName(planner, &options.planner);  // checked by --planner
  options.budget.set_seconds(budget_seconds);
  options.budget.set_simulations(budget_sims);
  if (budget_seconds == 0.0 && budget_sims == 0) options.budget.set_seconds(1.0);
  options.session_seed = seed;
  options.world_seed = seed;
  options.session.connection = connection;
  options.sensor_frames = mode == "sensor";
  options.frame_geometry = ferret::client::FrameGeometryFromName(frames);
  options.localization_sd = localization_sd;
  options.localization_yaw_sd = localization_yaw_sd;
  options.target_class = target_class;

  std::optional<ferret::client::RecordingWriter> recorder;
  absl::Status record_status;
  ferret::client::RemoteEpisode* running = nullptr;  // set once the session exists
  if (!record_dir.empty()) {
    // The recording starts with the config the session was created with (the server's
    // completed copy, target images included), at the first frame it accepted.
    options.on_observation = [&](const ferret::v1::Observation& o,
                                 const ferret::v1::StepReply& reply) {
      if (!record_status.ok()) return;
      if (!recorder) {
        auto writer = ferret::client::RecordingWriter::Create(
            record_dir, running->session().session().config());
        if (!writer.ok()) {
          record_status = writer.status();
          return;
        }
        recorder = *std::move(writer);
      }
      record_status = recorder->Add(o, reply.action());
    };
  }
  auto episode = ferret::client::RemoteEpisode::Start(stub.get(), *scene, options);
  if (!episode.ok()) {
    return Fail(fmt::format("cannot create a session on {}: {}", connection.server,
                            std::string(episode.status().message())));
  }
  ferret::client::RemoteEpisode& e = **episode;
  running = &e;
  if (!quiet) {
    std::printf("session %s on %s: scene %s, %zu objects, planner %s\n",
                e.result().session_id.c_str(), connection.server.c_str(), scene->name.c_str(),
                scene->objects.size(), planner.c_str());
  }
  absl::Status status;
  nlohmann::json trace_steps = nlohmann::json::array();
  while (true) {
    absl::StatusOr<bool> more = e.Advance();
    if (!more.ok()) {
      status = more.status();
      break;
    }
    if (!trace_file.empty()) {
      // The belief after this step: every object's P(target) (no picture, no log-odds).
      grpc::ClientContext ctx;
      ferret::client::Authorize(connection, &ctx);
      ferret::client::RouteTo(e.result().session_id, &ctx);
      ferret::v1::GetBeliefRequest request;
      request.set_session_id(e.result().session_id);
      ferret::v1::Belief belief;
      nlohmann::json objects = nlohmann::json::array();
      if (stub->GetBelief(&ctx, request, &belief).ok()) {
        for (const auto& o : belief.objects()) {
          objects.push_back(
              {{"id", o.object_id()}, {"p", o.target_probability()}, {"removed", o.removed()}});
        }
      }
      const auto& r = e.last_reply();
      trace_steps.push_back({{"step", e.result().steps},
                             {"action", e.result().actions.back()},
                             {"best_p", r.belief().best_target_probability()},
                             {"base_pose", belief.base_pose_index()},
                             {"new_objects", r.stats().new_objects()},
                             {"objects", objects}});
    }
    if (!quiet) {
      const auto& r = e.last_reply();
      const auto& st = r.stats();
      std::printf(
          "step %2d  %-22s detections %2d  objects %2u  best p %.2f  sims %7llu"
          " (+%llu replayed)  plan %.2f s  queue %.3f s%s\n",
          e.result().steps, e.result().actions.back().c_str(), e.last_detections(),
          r.belief().objects(), r.belief().best_target_probability(),
          static_cast<unsigned long long>(st.simulations_fresh()),
          static_cast<unsigned long long>(st.simulations_replayed()), st.planning_seconds(),
          st.queue_seconds(), r.action().overridden() ? "  [override]" : "");
      std::fflush(stdout);
    }
    if (!*more) break;
  }
  const auto& r = e.result();
  std::string outcome = status.ok() ? std::string(sim::ToString(r.outcome)) : "error";
  if (!png_file.empty() && !r.session_id.empty()) {
    grpc::ClientContext ctx;
    ferret::client::Authorize(connection, &ctx);
    ferret::client::RouteTo(r.session_id, &ctx);
    ferret::v1::GetBeliefRequest request;
    request.set_session_id(r.session_id);
    request.set_include_png(true);
    request.set_png_scale(8);
    ferret::v1::Belief belief;
    if (grpc::Status s = stub->GetBelief(&ctx, request, &belief); s.ok()) {
      std::ofstream(png_file, std::ios::binary) << belief.grid().png();
      if (!quiet) std::printf("belief written to %s\n", png_file.c_str());
    } else {
      std::fprintf(stderr, "ferret-sim: belief not written: %s\n", s.error_message().c_str());
    }
  }
  if (!trace_file.empty()) {
    const nlohmann::json trace = {{"scene", scene->name},
                                  {"planner", planner},
                                  {"session_id", r.session_id},
                                  {"outcome", outcome},
                                  {"steps", trace_steps}};
    std::ofstream out(trace_file);
    out << trace.dump(1) << "\n";
    if (!out) std::fprintf(stderr, "ferret-sim: cannot write %s\n", trace_file.c_str());
  }
  if (recorder && !quiet) {
    std::printf("recorded %d frames to %s\n", recorder->frames(), record_dir.c_str());
  }
  if (!record_status.ok()) {
    std::fprintf(stderr, "ferret-sim: recording: %s\n",
                 std::string(record_status.message()).c_str());
    if (status.ok()) status = record_status;
  }
  if (!keep_open) {
    grpc::ClientContext ctx;
    ferret::client::Authorize(connection, &ctx);
    ferret::client::RouteTo(r.session_id, &ctx);
    ferret::v1::CloseSessionRequest request;
    request.set_session_id(r.session_id);
    ferret::v1::Session closed;
    (void)stub->CloseSession(&ctx, request, &closed);
  }
  if (!quiet) {
    std::printf("outcome: %s after %d steps, discounted reward %.1f, planning %.2f s%s\n",
                outcome.c_str(), r.steps, r.discounted_reward, r.planning_seconds_total,
                status.ok() ? "" : (" (" + std::string(status.message()) + ")").c_str());
  }
  if (json) {
    nlohmann::json j = {{"session_id", r.session_id},
                        {"scene", scene->name},
                        {"planner", planner},
                        {"outcome", outcome},
                        {"steps", r.steps},
                        {"discounted_reward", r.discounted_reward},
                        {"planning_seconds_total", r.planning_seconds_total},
                        {"queue_seconds_total", r.queue_seconds_total},
                        {"fresh_simulations", r.fresh_simulations},
                        {"replayed_histories", r.replayed_histories},
                        {"reconnects", r.reconnects},
                        {"actions", r.actions}};
    if (!status.ok()) j["error"] = std::string(status.message());
    std::printf("%s\n", j.dump().c_str());
  }
  return status.ok() ? 0 : 1;
}
