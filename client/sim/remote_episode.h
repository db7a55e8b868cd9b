// RemoteEpisode: a simulated robot running one search episode of a scene against a ferretd:
// the world senses (measurement level: object measurements; sensor level: rendered RGB-D
// frames the server's perception turns into measurements), the server plans over the Connect
// stream, the world executes the returned action. Used by ferret-sim, ferret-bench and the server
// tests.
//
// An observation is drawn once per step and kept until the server accepted it, so that a
// retried or reconnected step sends exactly the same observation.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/robot_session.h"
#include "client/sim/simulated_robot.h"
#include "ferret/v1/service.grpc.pb.h"
#include "sim/measurement_world.h"
#include "sim/render/scene_renderer.h"
#include "sim/scene.h"

namespace ferret::client {

struct RemoteEpisodeOptions {
  v1::PlannerKind planner = v1::PLANNER_KIND_GPOMCP;
  v1::PlannerOptions planner_options;
  v1::PlanningBudget budget;       // per step; zero: the session default (1 s)
  std::uint64_t session_seed = 0;  // 0: the server draws one
  std::uint64_t world_seed = 1;
  sim::WorldOptions world;
  std::map<std::string, std::string> labels;
  RobotSessionOptions session;
  std::string request_id;  // for an idempotent CreateSession
  // Sensor level: frames rendered by the scene renderer, the target's reference images in the
  // session config, and localization error on the reported base pose (metres / radians, the
  // standard deviation of each component).
  bool sensor_frames = false;
  FrameGeometry frame_geometry = FrameGeometry::kCloud;  // the frames' cloud or depth image
  sim::RenderOptions render;
  int target_images = 4;
  double localization_sd = 0.0;
  double localization_yaw_sd = 0.0;
  // Sent as TargetDescription.class_name (for a server with a semantic detector); "" sends
  // none.
  std::string target_class;
  // Called with each observation the server accepted and its reply (before the action is
  // executed): what `ferret-sim --record` writes.
  std::function<void(const v1::Observation&, const v1::StepReply&)> on_observation;
};

struct RemoteEpisodeResult {
  std::string session_id;
  sim::EpisodeOutcome outcome = sim::EpisodeOutcome::kRunning;
  int steps = 0;
  double discounted_reward = 0.0;
  double planning_seconds_total = 0.0;  // server-side, from the step statistics
  double update_seconds_total = 0.0;    // belief update and replay before planning (server)
  double queue_seconds_total = 0.0;
  double perception_seconds_total = 0.0;  // server-side, sensor frames only
  double step_seconds_total = 0.0;        // client-side round trips
  std::uint64_t fresh_simulations = 0;
  std::uint64_t replayed_histories = 0;
  int reconnects = 0;
  std::vector<std::string> actions;  // ActionName of each step
};

class RemoteEpisode {
 public:
  // Creates the session on the server (its config from the scene) and the world.
  static absl::StatusOr<std::unique_ptr<RemoteEpisode>> Start(v1::Ferret::StubInterface* stub,
                                                              const sim::Scene& scene,
                                                              const RemoteEpisodeOptions& options);

  // One sense -> step -> execute. Returns true while the episode goes on. A failed step
  // changes nothing here (the same observation is sent again by the next call).
  absl::StatusOr<bool> Advance();
  // Runs Advance until the episode ends.
  absl::Status Run();
  // Continues on `stub` (a restarted server): attaches to the same session.
  absl::Status Reconnect(v1::Ferret::StubInterface* stub);

  const RemoteEpisodeResult& result() const { return result_; }
  const v1::StepReply& last_reply() const { return last_reply_; }
  // The round trip of the last step's call (without the world's sensing and acting).
  double last_step_seconds() const { return last_step_seconds_; }
  int last_detections() const { return robot_->last_detections(); }
  RobotSession& session() { return *session_; }

 private:
  RemoteEpisode() = default;

  RemoteEpisodeOptions options_;
  std::unique_ptr<SimulatedRobot> robot_;
  std::unique_ptr<RobotSession> session_;
  v1::PlannerOptions rewards_;  // the completed options: rewards and discount in force
  v1::StepReply last_reply_;
  double last_step_seconds_ = 0.0;
  RemoteEpisodeResult result_;
};

}  // namespace ferret::client
