#include "sim/scene.h"

#include <array>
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

namespace {

// How deep two objects may cut into each other before a scene is refused: boxes fitted to
// real objects touch, and the suite's nooks are walls that meet.
constexpr double kOverlapTolerance = 0.005;

// Whether two upright boxes, each shrunk by `margin` on every side, intersect: their z
// intervals overlap and no axis of either footprint separates the footprints.
bool BoxesIntersect(const world::Box& a, const world::Box& b, double margin) {
  const Eigen::Vector3d ea = (a.extents.array() - 2 * margin).max(0.0).matrix() * 0.5;
  const Eigen::Vector3d eb = (b.extents.array() - 2 * margin).max(0.0).matrix() * 0.5;
  if (std::abs(a.center.z() - b.center.z()) >= ea.z() + eb.z()) return false;
  const auto corners = [](const world::Box& box, const Eigen::Vector3d& e) {
    const double c = std::cos(box.yaw), s = std::sin(box.yaw);
    std::array<Eigen::Vector2d, 4> out;
    int k = 0;
    for (double u : {-1.0, 1.0}) {
      for (double v : {-1.0, 1.0}) {
        const double x = u * e.x(), y = v * e.y();
        out[k++] = box.center.head<2>() + Eigen::Vector2d(c * x - s * y, s * x + c * y);
      }
    }
    return out;
  };
  const auto ca = corners(a, ea), cb = corners(b, eb);
  for (double yaw : {a.yaw, b.yaw}) {
    for (const Eigen::Vector2d& axis : {Eigen::Vector2d(std::cos(yaw), std::sin(yaw)),
                                        Eigen::Vector2d(-std::sin(yaw), std::cos(yaw))}) {
      double amin = INFINITY, amax = -INFINITY, bmin = INFINITY, bmax = -INFINITY;
      for (const Eigen::Vector2d& p : ca) {
        amin = std::min(amin, p.dot(axis));
        amax = std::max(amax, p.dot(axis));
      }
      for (const Eigen::Vector2d& p : cb) {
        bmin = std::min(bmin, p.dot(axis));
        bmax = std::max(bmax, p.dot(axis));
      }
      if (amax <= bmin || bmax <= amin) return false;
    }
  }
  return true;
}

}  // namespace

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
  for (std::size_t i = 0; i < objects.size(); ++i) {
    for (std::size_t j = i + 1; j < objects.size(); ++j) {
      if (BoxesIntersect(objects[i].box, objects[j].box, kOverlapTolerance)) {
        return absl::InvalidArgumentError(fmt::format(
            "objects[{}] ('{}') and objects[{}] ('{}') cut into each other by more than {} m", i,
            objects[i].name, j, objects[j].name, kOverlapTolerance));
      }
    }
  }
  if (TargetIndex() < 0) {
    return absl::InvalidArgumentError(
        fmt::format("target '{}' names no object of the scene", target));
  }
  return absl::OkStatus();
}

}  // namespace ferret::sim
