// Workspace: what a search session knows before it starts: the searched region, the static
// furniture, the robot's discrete configurations (stand-off base poses, head presets, lift
// levels) and its geometry. It mirrors ferret.v1.Workspace and RobotModel (server/ converts),
// and loads from the scene YAML (scene_yaml.h). Values are checked by Validate().
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "world/camera.h"
#include "world/geometry.h"

namespace ferret::world {

struct Furniture {
  enum class Kind { kTable, kShelf, kWall, kObstacle };
  std::string name;
  Kind kind = Kind::kTable;
  Box box;
  // Shelf board tops (map z, ascending); a table's only surface is the top of its box.
  std::vector<double> shelf_levels;
  double board_thickness = 0.02;

  // Heights (map z) objects can stand on: the shelf levels, the table top, none otherwise.
  std::vector<double> SupportHeights() const;
  // What blocks the view: a shelf is its boards (thin slabs whose tops are the levels), the
  // other kinds are their whole box.
  std::vector<Box> OccluderBoxes() const;
};

struct BasePose {
  std::string name;
  double x = 0.0, y = 0.0, yaw = 0.0;  // map frame
};
struct HeadPreset {
  std::string name;
  double pan = 0.0;   // + left
  double tilt = 0.0;  // + down
};
struct LiftLevel {
  std::string name;
  double height = 0.0;  // of the camera above its lowest position
};

// The robot's geometry. FetchLike() and StretchLike() give documented defaults.
struct RobotModel {
  std::string name = "fetch";
  Intrinsics camera;
  // The head's pan/tilt centre in the base frame at the lowest lift level (x forward, y left,
  // z up); the camera's optical centre sits `camera_offset` ahead of it along the head's x.
  Eigen::Vector3d head_position{0.0, 0.0, 1.1};
  double camera_offset = 0.05;
  double gripper_max_opening = 0.10;  // wider objects cannot be grasped
  double arm_reach = 0.9;             // from the shoulder, for move-ability
};

// Fetch: head camera about 1.1 m high at the lowest torso, torso travel 0.4 m, 0.1 m gripper.
RobotModel FetchLike();
// Stretch: camera on a mast about 1.3 m high, the arm lift moves the gripper (not the camera),
// 0.15 m gripper opening (the sponge fingers); lift levels still model the reachable heights.
RobotModel StretchLike();
// "fetch" or "stretch"; INVALID_ARGUMENT otherwise.
absl::StatusOr<RobotModel> RobotModelByName(const std::string& name);

// A robot configuration: indices into the workspace's lists.
struct Configuration {
  int base = 0;
  int head = 0;
  int lift = 0;
  bool operator==(const Configuration&) const = default;
};

struct Workspace {
  // What the planner's types hold (the search state keeps each index in 8 bits, one action per
  // pose, preset and level shares the model's action list with the objects' actions, and the
  // model keeps a camera per configuration): Validate() refuses more.
  static constexpr int kMaxBasePoses = 64;
  static constexpr int kMaxHeadPresets = 16;
  static constexpr int kMaxLiftLevels = 16;
  static constexpr int kMaxConfigurations = 1024;  // base poses x head presets x lift levels
  // Every grid cell and every view ray is tested against each piece of furniture.
  static constexpr int kMaxFurniture = 64;

  Eigen::Vector3d bounds_min{-1.0, -1.0, 0.0};  // the searched region, map frame
  Eigen::Vector3d bounds_max{1.0, 1.0, 2.0};
  std::vector<Furniture> furniture;
  std::vector<BasePose> base_poses;
  std::vector<HeadPreset> head_presets;
  std::vector<LiftLevel> lift_levels;
  RobotModel robot;
  Configuration initial;

  // Names the field, the value and the rule of the first violation (INVALID_ARGUMENT), the
  // limits above included.
  absl::Status Validate() const;

  int num_configurations() const {
    return static_cast<int>(base_poses.size() * head_presets.size() * lift_levels.size());
  }
  int ConfigurationIndex(const Configuration& c) const {
    return (c.base * static_cast<int>(head_presets.size()) + c.head) *
               static_cast<int>(lift_levels.size()) +
           c.lift;
  }
  // The camera of configuration `c` (precondition: valid indices).
  Camera CameraAt(const Configuration& c) const;
};

}  // namespace ferret::world
