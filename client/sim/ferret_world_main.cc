// ferret-world: the simulated robot's world (SimulatedRobot) served over stdin/stdout, for
// clients in other languages (the Python client's ferret.sim.World) to run episodes with
// their own gRPC code. One JSON object per line each way; protobuf messages in their
// canonical JSON form (bytes as base64). Requests and their answers:
//
//   {"op": "config"}   -> {"config": SessionConfig}       the scene's session config
//   {"op": "observe"}  -> {"observation": Observation}    the same one until "execute"
//   {"op": "execute", "action": Action, "planner_options": PlannerOptions}
//                      -> {"running": bool, "outcome": "running|found|wrong_declaration|
//                          out_of_steps", "steps": n, "discounted_reward": r, "action": name}
//
// planner_options are the session's completed ones (Session.config.planner_options: the
// rewards and discount in force). A request that cannot be served gets {"error": "..."} and
// changes nothing; end of input ends the program (exit 0).
#include <cstdio>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "client/convert/proto_json.h"
#include "client/sim/simulated_robot.h"
#include "sim/scene_yaml.h"

namespace {

void Reply(const std::string& line) {
  std::fwrite(line.data(), 1, line.size(), stdout);
  std::fputc('\n', stdout);
  std::fflush(stdout);
}

void Error(const std::string& message) { Reply(nlohmann::json{{"error", message}}.dump()); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ferret-world: a simulated robot's world over stdin/stdout (JSON lines)"};
  std::string scene_file, mode = "measurement";
  ferret::client::SimulatedRobotOptions options;
  options.localization_sd = 0.02;
  options.localization_yaw_sd = 0.02;
  app.add_option("--scene", scene_file, "scene YAML file")->required();
  app.add_option("--mode", mode, "sensor | measurement")
      ->check(CLI::IsMember({"sensor", "measurement"}));
  app.add_option("--seed", options.world_seed, "seed of the world (and of the sensor noise)");
  app.add_option("--localization-sd", options.localization_sd,
                 "sensor mode: error (m, per axis) on the reported base pose (default 0.02)");
  app.add_option("--localization-yaw-sd", options.localization_yaw_sd,
                 "sensor mode: yaw error (rad) on the reported base pose (default 0.02)");
  CLI11_PARSE(app, argc, argv);
  options.sensor_frames = mode == "sensor";

  auto scene = ferret::sim::LoadSceneFile(scene_file);
  if (!scene.ok()) {
    std::fprintf(stderr, "ferret-world: %s\n", std::string(scene.status().message()).c_str());
    return 2;
  }
  auto robot = ferret::client::SimulatedRobot::Create(*scene, options);
  if (!robot.ok()) {
    std::fprintf(stderr, "ferret-world: %s\n", std::string(robot.status().message()).c_str());
    return 2;
  }
  ferret::client::SimulatedRobot& world = **robot;
  for (std::string line; std::getline(std::cin, line);) {
    if (line.empty()) continue;
    const nlohmann::json request = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (!request.is_object() || !request.contains("op") || !request["op"].is_string()) {
      Error("each request is a JSON object with an \"op\"");
      continue;
    }
    const std::string op = request["op"];
    if (op == "config") {
      Reply("{\"config\":" + ferret::client::ProtoToJson(world.config()) + "}");
    } else if (op == "observe") {
      Reply("{\"observation\":" + ferret::client::ProtoToJson(world.Observe()) + "}");
    } else if (op == "execute") {
      ferret::v1::Action action;
      ferret::v1::PlannerOptions rewards;
      absl::Status valid =
          request.contains("action")
              ? ferret::client::ProtoFromJson(request["action"].dump(), "execute: action", &action)
              : absl::InvalidArgumentError("execute: no \"action\"");
      if (valid.ok()) {
        valid = request.contains("planner_options")
                    ? ferret::client::ProtoFromJson(request["planner_options"].dump(),
                                                    "execute: planner_options", &rewards)
                    : absl::InvalidArgumentError("execute: no \"planner_options\"");
      }
      if (!valid.ok()) {
        Error(std::string(valid.message()));
        continue;
      }
      if (world.outcome() != ferret::sim::EpisodeOutcome::kRunning) {
        Error("execute: the episode has ended");
        continue;
      }
      const bool running = world.Execute(action, rewards);
      nlohmann::json out = {{"running", running},
                            {"outcome", std::string(ferret::sim::ToString(world.outcome()))},
                            {"steps", world.steps()},
                            {"discounted_reward", world.discounted_reward()}};
      if (!world.actions().empty()) out["action"] = world.actions().back();
      Reply(out.dump());
    } else {
      Error("unknown op \"" + op + "\" (config, observe, execute)");
    }
  }
  return 0;
}
