// SimulatedRobot: the world side of a simulated search episode, without any connection: the
// session config a robot in this scene would send, the observation it senses now (measurement
// level: object measurements; sensor level: a rendered RGB-D frame and a noisy base pose),
// and the execution of the server's action with the reward of what really happened.
// RemoteEpisode drives one through a RobotSession; ferret-world serves one over a pipe to
// clients in other languages.
//
// An observation is drawn once per step and kept until Execute, so that a resent step sends
// exactly the same observation. Not thread-safe.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/sensor_frame_packing.h"
#include "ferret/v1/service.pb.h"
#include "sim/measurement_world.h"
#include "sim/render/scene_renderer.h"
#include "sim/scene.h"

namespace ferret::client {

struct SimulatedRobotOptions {
  std::uint64_t world_seed = 1;
  sim::WorldOptions world;
  // Sensor level: frames rendered by the scene renderer, the target's reference images in the
  // session config, and localization error on the reported base pose (metres / radians, the
  // standard deviation of each component).
  bool sensor_frames = false;
  // The frames' geometry: the organized cloud, or a 16-bit depth image (a sixth of the bytes).
  FrameGeometry frame_geometry = FrameGeometry::kCloud;
  sim::RenderOptions render;
  int target_images = 4;
  double localization_sd = 0.0;
  double localization_yaw_sd = 0.0;
};

class SimulatedRobot {
 public:
  static absl::StatusOr<std::unique_ptr<SimulatedRobot>> Create(
      const sim::Scene& scene, const SimulatedRobotOptions& options);

  // The scene's session config (workspace, robot, target; the reference images at sensor
  // level, the "scene" label); planner, options and seed are the caller's.
  const v1::SessionConfig& config() const { return config_; }
  // What the robot senses now; the same observation until Execute.
  const v1::Observation& Observe();
  // Executes the server's action; `rewards` are the session's completed planner options (the
  // rewards and discount in force). False once the episode has ended: the target found or a
  // wrong declaration, the server's `done`, or a reply without an action (out of steps).
  bool Execute(const v1::Action& action, const v1::PlannerOptions& rewards);

  sim::EpisodeOutcome outcome() const { return outcome_; }
  int steps() const { return steps_; }
  double discounted_reward() const { return discounted_reward_; }
  const std::vector<std::string>& actions() const { return actions_; }  // ActionName of each
  int last_detections() const { return last_detections_; }  // objects measured in the last view
  const sim::Scene& scene() const { return scene_; }

 private:
  SimulatedRobot() = default;
  // The measured observation's robot state with a rendered frame instead of the measurements.
  v1::Observation SensorObservation(const v1::Observation& measured);

  sim::Scene scene_;
  SimulatedRobotOptions options_;
  v1::SessionConfig config_;
  std::unique_ptr<sim::MeasurementWorld> world_;
  std::unique_ptr<sim::SceneRenderer> renderer_;  // sensor level only
  world::Rng sensor_rng_{1};
  std::optional<v1::Observation> pending_;
  std::uint64_t last_action_id_ = 0;
  double discount_ = 1.0;
  int last_detections_ = 0;
  int steps_ = 0;
  double discounted_reward_ = 0.0;
  sim::EpisodeOutcome outcome_ = sim::EpisodeOutcome::kRunning;
  std::vector<std::string> actions_;
};

}  // namespace ferret::client
