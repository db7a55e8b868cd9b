#include "client/sim/remote_episode.h"

#include <chrono>

namespace ferret::client {

absl::StatusOr<std::unique_ptr<RemoteEpisode>> RemoteEpisode::Start(
    v1::Ferret::StubInterface* stub, const sim::Scene& scene, const RemoteEpisodeOptions& options) {
  std::unique_ptr<RemoteEpisode> e(new RemoteEpisode());
  e->options_ = options;
  SimulatedRobotOptions robot;
  robot.world_seed = options.world_seed;
  robot.world = options.world;
  robot.sensor_frames = options.sensor_frames;
  robot.frame_geometry = options.frame_geometry;
  robot.render = options.render;
  robot.target_images = options.target_images;
  robot.localization_sd = options.localization_sd;
  robot.localization_yaw_sd = options.localization_yaw_sd;
  auto created = SimulatedRobot::Create(scene, robot);
  if (!created.ok()) return created.status();
  e->robot_ = *std::move(created);
  v1::SessionConfig config = e->robot_->config();
  if (!options.target_class.empty()) config.mutable_target()->set_class_name(options.target_class);
  config.set_planner(options.planner);
  *config.mutable_planner_options() = options.planner_options;
  config.set_seed(options.session_seed);
  for (const auto& [k, v] : options.labels) (*config.mutable_labels())[k] = v;
  (*config.mutable_labels())["scene"] = scene.name;
  auto session = RobotSession::Create(stub, config, options.session, options.request_id);
  if (!session.ok()) return session.status();
  e->session_ = *std::move(session);
  e->rewards_ = e->session_->session().config().planner_options();
  e->result_.session_id = e->session_->id();
  return e;
}

absl::StatusOr<bool> RemoteEpisode::Advance() {
  if (result_.outcome != sim::EpisodeOutcome::kRunning) return false;
  const v1::Observation& observation = robot_->Observe();
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<v1::StepReply> reply = session_->Step(observation, options_.budget);
  result_.reconnects = session_->reconnects();
  if (!reply.ok()) return reply.status();
  last_step_seconds_ =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result_.step_seconds_total += last_step_seconds_;
  last_reply_ = *reply;
  if (options_.on_observation) options_.on_observation(observation, *reply);
  const v1::PlanStats& st = reply->stats();
  result_.planning_seconds_total += st.planning_seconds();
  result_.update_seconds_total += st.belief_update_seconds() + st.replay_seconds();
  result_.queue_seconds_total += st.queue_seconds();
  result_.perception_seconds_total += st.perception_seconds();
  result_.fresh_simulations += st.simulations_fresh();
  result_.replayed_histories += st.simulations_replayed();
  const bool more = robot_->Execute(reply->action(), rewards_);
  result_.steps = robot_->steps();
  result_.actions = robot_->actions();
  result_.discounted_reward = robot_->discounted_reward();
  result_.outcome = robot_->outcome();
  return more;
}

absl::Status RemoteEpisode::Run() {
  while (true) {
    absl::StatusOr<bool> more = Advance();
    if (!more.ok()) return more.status();
    if (!*more) return absl::OkStatus();
  }
}

absl::Status RemoteEpisode::Reconnect(v1::Ferret::StubInterface* stub) {
  const std::uint64_t next = session_->next_sequence();
  auto session = RobotSession::Attach(stub, result_.session_id, options_.session);
  if (!session.ok()) return session.status();
  session_ = *std::move(session);
  session_->ResumeAt(next);
  return absl::OkStatus();
}

}  // namespace ferret::client
