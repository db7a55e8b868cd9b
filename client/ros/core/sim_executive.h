// SimExecutive: a simulated robot for middleware nodes: the scene's world renders what the
// robot's camera sees (SimulatedRobot at sensor level), the node publishes it as the robot's
// drivers would, and the planned actions that come back are executed in that world. The ROS
// node ferret_sim_robot is one (it stands in for a robot and its executive in the tests and
// the demo); its frames are byte for byte those `ferret-sim --sensor-frames` sends.
//
// The header compiles as C++17 (the ROS 1 adapter includes it). Not thread-safe.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/ros/core/bridge_types.h"

namespace ferret::client::ros_bridge {

struct SimExecutiveOptions {
  std::string scene_file;  // a scene YAML of scenes/
  std::uint64_t world_seed = 1;
  int target_images = 4;  // reference images rendered for the goal
};

class SimExecutive {
 public:
  // INVALID_ARGUMENT or NOT_FOUND for a scene that cannot be loaded or rendered.
  static absl::StatusOr<std::unique_ptr<SimExecutive>> Create(const SimExecutiveOptions& options);
  ~SimExecutive();
  SimExecutive(const SimExecutive&) = delete;
  SimExecutive& operator=(const SimExecutive&) = delete;

  // What the robot's sensors give now, with the outcome of the last action executed: the same
  // capture until Execute.
  SensorCapture Capture();
  // The target's reference images (PNG), as a goal carries them.
  std::vector<std::string> TargetImages() const;
  // Executes `step` (the action the server planned); false once the episode has ended (found,
  // a wrong declaration, or the search's end).
  bool Execute(const PlannedStep& step);
  std::string outcome() const;  // "running", "found", "wrong declaration", "out of steps"
  int steps() const;
  const std::vector<std::string>& actions() const;  // the name of each action executed
  std::string scene_name() const;

 private:
  struct Impl;
  explicit SimExecutive(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ferret::client::ros_bridge
