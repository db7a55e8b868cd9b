#include "client/ros/core/sim_executive.h"

#include "client/ros/core/capture_convert.h"
#include "client/sim/simulated_robot.h"
#include "sim/scene_yaml.h"

namespace ferret::client::ros_bridge {

struct SimExecutive::Impl {
  std::unique_ptr<SimulatedRobot> robot;
};

absl::StatusOr<std::unique_ptr<SimExecutive>> SimExecutive::Create(
    const SimExecutiveOptions& options) {
  auto scene = sim::LoadSceneFile(options.scene_file);
  if (!scene.ok()) return scene.status();
  SimulatedRobotOptions robot;
  robot.world_seed = options.world_seed;
  robot.sensor_frames = true;
  robot.target_images = options.target_images;
  auto created = SimulatedRobot::Create(*scene, robot);
  if (!created.ok()) return created.status();
  auto impl = std::make_unique<Impl>();
  impl->robot = *std::move(created);
  return std::unique_ptr<SimExecutive>(new SimExecutive(std::move(impl)));
}

SimExecutive::SimExecutive(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SimExecutive::~SimExecutive() = default;

SensorCapture SimExecutive::Capture() { return ToCapture(impl_->robot->Observe()); }

std::vector<std::string> SimExecutive::TargetImages() const {
  const auto& images = impl_->robot->config().target().images();
  return {images.begin(), images.end()};
}

bool SimExecutive::Execute(const PlannedStep& step) {
  // The rewards only weigh the episode's discounted reward, which nobody here reads.
  return impl_->robot->Execute(ToAction(step), v1::PlannerOptions());
}

std::string SimExecutive::outcome() const {
  return std::string(sim::ToString(impl_->robot->outcome()));
}
int SimExecutive::steps() const { return impl_->robot->steps(); }
const std::vector<std::string>& SimExecutive::actions() const { return impl_->robot->actions(); }
std::string SimExecutive::scene_name() const { return impl_->robot->scene().name; }

}  // namespace ferret::client::ros_bridge
