#include "client/sim/simulated_robot.h"

#include <cmath>

#include "client/convert/scene_convert.h"
#include "client/sensor_frame_packing.h"

namespace ferret::client {

namespace os = planner::object_search;

absl::StatusOr<std::unique_ptr<SimulatedRobot>> SimulatedRobot::Create(
    const sim::Scene& scene, const SimulatedRobotOptions& options) {
  std::unique_ptr<SimulatedRobot> r(new SimulatedRobot());
  r->scene_ = scene;
  r->options_ = options;
  auto world = sim::MeasurementWorld::Create(scene, options.world, options.world_seed);
  if (!world.ok()) return world.status();
  r->world_ = *std::move(world);
  r->config_ = SessionConfigFor(scene);
  if (options.sensor_frames) {
    auto renderer = sim::SceneRenderer::Create(scene, options.render);
    if (!renderer.ok()) return renderer.status();
    r->renderer_ = *std::move(renderer);
    r->sensor_rng_ = world::Rng(options.world_seed ^ 0x5EB5EB5EULL);
    for (const perception::Image& im : r->renderer_->TargetImages(options.target_images, 0.45)) {
      r->config_.mutable_target()->add_images(perception::EncodePng(im));
    }
  }
  (*r->config_.mutable_labels())["scene"] = scene.name;
  return r;
}

v1::Observation SimulatedRobot::SensorObservation(const v1::Observation& measured) {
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
  *o.mutable_sensor_frame() = PackSensorFrame(
      frame.cloud.points, frame.cloud.width, frame.cloud.height, frame.image.bgr,
      camera.intrinsics(), base.inverse() * camera.camera_to_map(), options_.frame_geometry);
  return o;
}

const v1::Observation& SimulatedRobot::Observe() {
  if (!pending_) {
    const world::Measurement m = world_->Observe();
    last_detections_ = static_cast<int>(m.objects.size());
    pending_ = ToObservation(m, scene_.workspace, last_action_id_);
    if (renderer_) pending_ = SensorObservation(*pending_);
  }
  return *pending_;
}

bool SimulatedRobot::Execute(const v1::Action& action, const v1::PlannerOptions& rewards) {
  if (outcome_ != sim::EpisodeOutcome::kRunning) return false;
  pending_.reset();
  if (action.kind_case() == v1::Action::KIND_NOT_SET) {
    outcome_ = sim::EpisodeOutcome::kOutOfSteps;
    return false;
  }
  last_action_id_ = action.action_id();
  std::uint64_t track = 0;
  const os::ActionChoice choice = FromProto(action, *world_, &track);
  world_->Execute(choice, track);
  ++steps_;
  actions_.push_back(ActionName(action, scene_.workspace));
  // The reward of what really happened, with the session's rewards and discount.
  double reward = rewards.reward_step();
  if (world_->outcome() == sim::EpisodeOutcome::kFound) reward = rewards.reward_declare();
  if (world_->outcome() == sim::EpisodeOutcome::kWrongDeclaration) {
    reward = -rewards.reward_declare();
  }
  if (choice.kind == os::ObjectSearchModel::Kind::kRemove &&
      world_->last_outcome() == world::ActionOutcome::kFailed) {
    reward += rewards.reward_failed_remove();
  }
  discounted_reward_ += discount_ * reward;
  discount_ *= rewards.discount();
  if (world_->outcome() != sim::EpisodeOutcome::kRunning) {
    outcome_ = world_->outcome();
    return false;
  }
  if (action.done()) {
    outcome_ = sim::EpisodeOutcome::kOutOfSteps;
    return false;
  }
  return true;
}

}  // namespace ferret::client
