#include "world/workspace.h"

#include <cmath>

#include <fmt/format.h>

namespace ferret::world {

std::vector<double> Furniture::SupportHeights() const {
  switch (kind) {
    case Kind::kTable:
      return {box.center.z() + box.extents.z() * 0.5};
    case Kind::kShelf:
      return shelf_levels;
    default:
      return {};
  }
}

std::vector<Box> Furniture::OccluderBoxes() const {
  if (kind != Kind::kShelf) return {box};
  std::vector<Box> boards;
  for (double level : shelf_levels) {
    Box b = box;
    b.extents.z() = board_thickness;
    b.center.z() = level - board_thickness * 0.5;
    boards.push_back(b);
  }
  return boards;
}

RobotModel FetchLike() {
  RobotModel r;
  r.name = "fetch";
  r.camera = Intrinsics{640, 480, 554.0, 554.0, 319.5, 239.5, 0.35, 4.0};
  r.head_position = {0.05, 0.0, 1.05};
  r.camera_offset = 0.06;
  r.gripper_max_opening = 0.10;
  r.arm_reach = 0.95;
  return r;
}

RobotModel StretchLike() {
  RobotModel r;
  r.name = "stretch";
  r.camera = Intrinsics{640, 480, 610.0, 610.0, 319.5, 239.5, 0.3, 4.0};
  r.head_position = {0.0, 0.0, 1.29};
  r.camera_offset = 0.04;
  r.gripper_max_opening = 0.15;
  r.arm_reach = 0.52;
  return r;
}

absl::StatusOr<RobotModel> RobotModelByName(const std::string& name) {
  if (name == "fetch") return FetchLike();
  if (name == "stretch") return StretchLike();
  return absl::InvalidArgumentError(
      fmt::format("robot model '{}' is unknown; known: fetch, stretch", name));
}

namespace {

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

absl::Status Check(bool ok, const std::string& what) {
  return ok ? absl::OkStatus() : absl::InvalidArgumentError("Workspace::" + what);
}

}  // namespace

absl::Status Workspace::Validate() const {
  if (!Finite(bounds_min) || !Finite(bounds_max) ||
      (bounds_min.array() >= bounds_max.array()).any()) {
    return Check(false, fmt::format("bounds = [{}, {}, {}] .. [{}, {}, {}], must be finite with "
                                    "min < max on every axis",
                                    bounds_min.x(), bounds_min.y(), bounds_min.z(), bounds_max.x(),
                                    bounds_max.y(), bounds_max.z()));
  }
  if (base_poses.empty()) return Check(false, "base_poses is empty, needs at least one");
  if (head_presets.empty()) return Check(false, "head_presets is empty, needs at least one");
  if (lift_levels.empty()) return Check(false, "lift_levels is empty, needs at least one");
  const auto at_most = [](const char* field, std::size_t n, int limit) {
    return Check(n <= static_cast<std::size_t>(limit),
                 fmt::format("{} has {} entries, at most {}", field, n, limit));
  };
  if (absl::Status s = at_most("base_poses", base_poses.size(), kMaxBasePoses); !s.ok()) return s;
  if (absl::Status s = at_most("furniture", furniture.size(), kMaxFurniture); !s.ok()) return s;
  if (absl::Status s = at_most("head_presets", head_presets.size(), kMaxHeadPresets); !s.ok()) {
    return s;
  }
  if (absl::Status s = at_most("lift_levels", lift_levels.size(), kMaxLiftLevels); !s.ok()) {
    return s;
  }
  const std::size_t configurations = base_poses.size() * head_presets.size() * lift_levels.size();
  if (configurations > static_cast<std::size_t>(kMaxConfigurations)) {
    return Check(false, fmt::format("configurations = {} base poses x {} head presets x {} lift "
                                    "levels = {}, at most {}",
                                    base_poses.size(), head_presets.size(), lift_levels.size(),
                                    configurations, kMaxConfigurations));
  }
  for (std::size_t i = 0; i < base_poses.size(); ++i) {
    const BasePose& b = base_poses[i];
    if (!std::isfinite(b.x) || !std::isfinite(b.y) || !std::isfinite(b.yaw)) {
      return Check(
          false, fmt::format("base_poses[{}] = ({}, {}, {}), must be finite", i, b.x, b.y, b.yaw));
    }
  }
  for (std::size_t i = 0; i < head_presets.size(); ++i) {
    const HeadPreset& h = head_presets[i];
    if (!std::isfinite(h.pan) || !std::isfinite(h.tilt) || std::abs(h.tilt) > 1.6) {
      return Check(false, fmt::format("head_presets[{}] = (pan {}, tilt {}), must be finite "
                                      "with |tilt| <= 1.6 rad",
                                      i, h.pan, h.tilt));
    }
  }
  for (std::size_t i = 0; i < lift_levels.size(); ++i) {
    if (!std::isfinite(lift_levels[i].height) || lift_levels[i].height < 0.0) {
      return Check(false, fmt::format("lift_levels[{}].height = {}, must be finite and >= 0", i,
                                      lift_levels[i].height));
    }
  }
  for (std::size_t i = 0; i < furniture.size(); ++i) {
    const Box& b = furniture[i].box;
    if (!Finite(b.center) || !std::isfinite(b.yaw) || !Finite(b.extents) ||
        (b.extents.array() <= 0.0).any()) {
      return Check(false, fmt::format("furniture[{}] ('{}') box must be finite with extents > 0", i,
                                      furniture[i].name));
    }
    const double t = furniture[i].board_thickness;
    if (!std::isfinite(t) || t <= 0.0) {
      return Check(false, fmt::format("furniture[{}] ('{}') board_thickness = {}, must be finite "
                                      "and > 0",
                                      i, furniture[i].name, t));
    }
  }
  const Intrinsics& k = robot.camera;
  if (k.width <= 0 || k.height <= 0 || !(k.fx > 0) || !(k.fy > 0) || !(k.min_range > 0) ||
      !(k.max_range > k.min_range)) {
    return Check(false, fmt::format("robot.camera = {}x{} fx {} fy {} range [{}, {}], needs "
                                    "positive size and focal lengths and 0 < min < max range",
                                    k.width, k.height, k.fx, k.fy, k.min_range, k.max_range));
  }
  const auto valid = [](int i, std::size_t n) { return i >= 0 && static_cast<std::size_t>(i) < n; };
  if (!valid(initial.base, base_poses.size()) || !valid(initial.head, head_presets.size()) ||
      !valid(initial.lift, lift_levels.size())) {
    return Check(false, fmt::format("initial = (base {}, head {}, lift {}), must index the "
                                    "configuration lists",
                                    initial.base, initial.head, initial.lift));
  }
  return absl::OkStatus();
}

Camera Workspace::CameraAt(const Configuration& c) const {
  const BasePose& b = base_poses[static_cast<std::size_t>(c.base)];
  const HeadPreset& h = head_presets[static_cast<std::size_t>(c.head)];
  const LiftLevel& l = lift_levels[static_cast<std::size_t>(c.lift)];
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  base.translate(Eigen::Vector3d(b.x, b.y, 0.0));
  base.rotate(Eigen::AngleAxisd(b.yaw, Eigen::Vector3d::UnitZ()));
  // Head frame (x forward, y left, z up): pan about z, then tilt down about y.
  Eigen::Isometry3d head = Eigen::Isometry3d::Identity();
  head.translate(robot.head_position + Eigen::Vector3d(0.0, 0.0, l.height));
  head.rotate(Eigen::AngleAxisd(h.pan, Eigen::Vector3d::UnitZ()));
  head.rotate(Eigen::AngleAxisd(h.tilt, Eigen::Vector3d::UnitY()));
  head.translate(Eigen::Vector3d(robot.camera_offset, 0.0, 0.0));
  // Optical frame: z along the head's x, x along the head's -y, y along the head's -z.
  Eigen::Matrix3d optical;
  optical.col(0) = -Eigen::Vector3d::UnitY();
  optical.col(1) = -Eigen::Vector3d::UnitZ();
  optical.col(2) = Eigen::Vector3d::UnitX();
  Eigen::Isometry3d to_optical = Eigen::Isometry3d::Identity();
  to_optical.linear() = optical;
  return Camera(base * head * to_optical, robot.camera);
}

}  // namespace ferret::world
