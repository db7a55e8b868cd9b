// Scene: a search problem's ground truth: the workspace plus the objects on it and which one
// is the target. The measurement-level world and the sensor-level simulator both read scenes
// from YAML (scene_yaml.h); the planner itself only ever sees the workspace and what the
// robot detects.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "world/geometry.h"
#include "world/workspace.h"

namespace ferret::sim {

struct SceneObject {
  enum class Shape { kBox, kCylinder };
  std::string name;
  Shape shape = Shape::kBox;
  // The object's upright box; a cylinder's is its bounding box (extents x = y = diameter).
  world::Box box;
  std::string class_name;
  bool movable = true;  // the robot can pick it at all
  bool heavy = false;   // a pick may fail (the world decides how often)
};

struct Scene {
  std::string name;
  world::Workspace workspace;
  std::vector<SceneObject> objects;
  std::string target;  // name of the target object

  // Index of the target in `objects`, or -1.
  int TargetIndex() const;
  // The workspace's checks, unique object names, finite boxes with extents > 0 inside the
  // workspace bounds, and a target that names an object.
  absl::Status Validate() const;
};

}  // namespace ferret::sim
