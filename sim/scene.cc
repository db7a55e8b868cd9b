#include "sim/scene.h"

#include <cmath>
#include <set>

#include <fmt/format.h>

namespace ferret::sim {

int Scene::TargetIndex() const {
  for (std::size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].name == target) return static_cast<int>(i);
  }
  return -1;
}

absl::Status Scene::Validate() const {
  if (absl::Status s = workspace.Validate(); !s.ok()) return s;
  std::set<std::string> names;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const SceneObject& o = objects[i];
    if (o.name.empty())
      return absl::InvalidArgumentError(fmt::format("objects[{}] has no name", i));
    if (!names.insert(o.name).second) {
      return absl::InvalidArgumentError(
          fmt::format("objects[{}]: name '{}' is used twice", i, o.name));
    }
    const world::Box& b = o.box;
    if (!b.center.allFinite() || !std::isfinite(b.yaw) || !b.extents.allFinite() ||
        (b.extents.array() <= 0.0).any()) {
      return absl::InvalidArgumentError(
          fmt::format("objects[{}] ('{}'): box must be finite with extents > 0", i, o.name));
    }
    if ((b.center.array() < workspace.bounds_min.array()).any() ||
        (b.center.array() > workspace.bounds_max.array()).any()) {
      return absl::InvalidArgumentError(
          fmt::format("objects[{}] ('{}'): centre ({}, {}, {}) is outside the workspace bounds", i,
                      o.name, b.center.x(), b.center.y(), b.center.z()));
    }
  }
  if (TargetIndex() < 0) {
    return absl::InvalidArgumentError(
        fmt::format("target '{}' names no object of the scene", target));
  }
  return absl::OkStatus();
}

}  // namespace ferret::sim
