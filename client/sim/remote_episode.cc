#include "client/sim/remote_episode.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "client/convert/scene_convert.h"
#include "client/sensor_frame_packing.h"

namespace ferret::client {

namespace os = planner::object_search;

absl::StatusOr<std::unique_ptr<RemoteEpisode>> RemoteEpisode::Start(
    v1::Ferret::StubInterface* stub, const sim::Scene& scene, const RemoteEpisodeOptions& options) {
  std::unique_ptr<RemoteEpisode> e(new RemoteEpisode());
  e->scene_ = scene;
  e->options_ = options;
  auto world = sim::MeasurementWorld::Create(scene, options.world, options.world_seed);
  if (!world.ok()) return world.status();
  e->world_ = *std::move(world);
  v1::SessionConfig config = SessionConfigFor(scene);
  if (options.sensor_frames) {
    auto renderer = sim::SceneRenderer::Create(scene, options.render);
    if (!renderer.ok()) return renderer.status();
    e->renderer_ = *std::move(renderer);
    e->sensor_rng_ = world::Rng(options.world_seed ^ 0x5EB5EB5EULL);
    for (const perception::Image& im : e->renderer_->TargetImages(options.target_images, 0.45)) {
      config.mutable_target()->add_images(perception::EncodePng(im));
    }
  }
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

v1::Observation RemoteEpisode::SensorObservation(const v1::Observation& measured) {
  const world::Configuration c = world_->config();
  const world::Camera camera = scene_.workspace.CameraAt(c);
  std::vector<bool> present(scene_.objects.size());
  for (std::size_t i = 0; i < present.size(); ++i)
    present[i] = !world_->removed(static_cast<int>(i));
  sim::RenderedFrame frame = renderer_->Render(camera, present, &sensor_rng_);
  v1::Observation o;
  *o.mutable_robot() = measured.robot();
  const world::BasePose& b = scene_.workspace.base_poses[static_cast<std::size_t>(c.base)];
  const Eigen::Isometry3d base =
      Eigen::Translation3d(b.x, b.y, 0.0) * Eigen::AngleAxisd(b.yaw, Eigen::Vector3d::UnitZ());
  auto normal = [this] { return sensor_rng_.Normal(); };
  v1::Pose2D* reported = o.mutable_robot()->mutable_base_pose();
  reported->set_x(b.x + options_.localization_sd * normal());
  reported->set_y(b.y + options_.localization_sd * normal());
  reported->set_yaw(b.yaw + options_.localization_yaw_sd * normal());
  *o.mutable_sensor_frame() =
      PackSensorFrame(frame.cloud.points, frame.cloud.width, frame.cloud.height, frame.image.bgr,
                      camera.intrinsics(), base.inverse() * camera.camera_to_map());
  return o;
}

absl::StatusOr<bool> RemoteEpisode::Advance() {
  if (result_.outcome != sim::EpisodeOutcome::kRunning) return false;
  if (!pending_) {
    const world::Measurement m = world_->Observe();
    last_detections_ = static_cast<int>(m.objects.size());
    pending_ = ToObservation(m, scene_.workspace, last_action_id_);
    if (renderer_) pending_ = SensorObservation(*pending_);
  }
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<v1::StepReply> reply = session_->Step(*pending_, options_.budget);
  result_.reconnects = session_->reconnects();
  if (!reply.ok()) return reply.status();
  last_step_seconds_ =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result_.step_seconds_total += last_step_seconds_;
  pending_.reset();
  last_reply_ = *reply;
  const v1::PlanStats& st = reply->stats();
  result_.planning_seconds_total += st.planning_seconds();
  result_.update_seconds_total += st.belief_update_seconds() + st.replay_seconds();
  result_.queue_seconds_total += st.queue_seconds();
  result_.perception_seconds_total += st.perception_seconds();
  result_.fresh_simulations += st.simulations_fresh();
  result_.replayed_histories += st.simulations_replayed();
  const v1::Action& action = reply->action();
  if (action.kind_case() == v1::Action::KIND_NOT_SET) {
    result_.outcome = sim::EpisodeOutcome::kOutOfSteps;
    return false;
  }
  last_action_id_ = action.action_id();
  std::uint64_t track = 0;
  const os::ActionChoice choice = FromProto(action, *world_, &track);
  world_->Execute(choice, track);
  ++result_.steps;
  result_.actions.push_back(ActionName(action, scene_.workspace));
  // The reward of what really happened, with the session's rewards and discount.
  double reward = rewards_.reward_step();
  if (world_->outcome() == sim::EpisodeOutcome::kFound) reward = rewards_.reward_declare();
  if (world_->outcome() == sim::EpisodeOutcome::kWrongDeclaration) {
    reward = -rewards_.reward_declare();
  }
  if (choice.kind == os::ObjectSearchModel::Kind::kRemove &&
      world_->last_outcome() == world::ActionOutcome::kFailed) {
    reward += rewards_.reward_failed_remove();
  }
  result_.discounted_reward += discount_ * reward;
  discount_ *= rewards_.discount();
  if (world_->outcome() != sim::EpisodeOutcome::kRunning) {
    result_.outcome = world_->outcome();
    return false;
  }
  if (action.done()) {
    result_.outcome = sim::EpisodeOutcome::kOutOfSteps;
    return false;
  }
  return true;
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
