#include "server/convert/observation_convert.h"

#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <fmt/format.h>

#include "server/convert/geometry_convert.h"

namespace ferret::server {
namespace {

namespace os = planner::object_search;

absl::Status Bad(const std::string& message) { return absl::InvalidArgumentError(message); }

double AngleDiff(double a, double b) {
  double d = std::remainder(a - b, 2.0 * std::numbers::pi);
  return std::abs(d);
}

absl::Status MatchConfiguration(const v1::RobotState& r, const world::Workspace& w,
                                const ObservationLimits& limits, world::Configuration* out) {
  const v1::Pose2D& b = r.base_pose();
  if (!std::isfinite(b.x()) || !std::isfinite(b.y()) || !std::isfinite(b.yaw())) {
    return Bad(
        fmt::format("robot.base_pose = ({}, {}, {}), must be finite", b.x(), b.y(), b.yaw()));
  }
  if (!std::isfinite(r.head_pan()) || !std::isfinite(r.head_tilt()) ||
      !std::isfinite(r.lift_height())) {
    return Bad("robot.head_pan, head_tilt and lift_height must be finite");
  }
  for (double v : r.base_covariance().values()) {
    if (!std::isfinite(v)) return Bad("robot.base_covariance must be finite");
  }
  if (r.base_covariance().values_size() != 0 && r.base_covariance().values_size() != 9) {
    return Bad(fmt::format("robot.base_covariance has {} values, must have 9 or none",
                           r.base_covariance().values_size()));
  }
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < w.base_poses.size(); ++i) {
    const double d = std::hypot(w.base_poses[i].x - b.x(), w.base_poses[i].y - b.y());
    if (d < best) {
      best = d;
      out->base = static_cast<int>(i);
    }
  }
  if (best > limits.base_tolerance) {
    return Bad(
        fmt::format("robot.base_pose ({:.3f}, {:.3f}) is {:.2f} m from the nearest "
                    "stand-off pose '{}', more than {} m",
                    b.x(), b.y(), best, w.base_poses[static_cast<std::size_t>(out->base)].name,
                    limits.base_tolerance));
  }
  best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < w.head_presets.size(); ++i) {
    const double d = std::max(AngleDiff(w.head_presets[i].pan, r.head_pan()),
                              AngleDiff(w.head_presets[i].tilt, r.head_tilt()));
    if (d < best) {
      best = d;
      out->head = static_cast<int>(i);
    }
  }
  if (best > limits.angle_tolerance) {
    return Bad(
        fmt::format("robot head (pan {:.3f}, tilt {:.3f}) is {:.2f} rad from the nearest "
                    "head preset, more than {}",
                    r.head_pan(), r.head_tilt(), best, limits.angle_tolerance));
  }
  best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < w.lift_levels.size(); ++i) {
    const double d = std::abs(w.lift_levels[i].height - r.lift_height());
    if (d < best) {
      best = d;
      out->lift = static_cast<int>(i);
    }
  }
  if (best > limits.lift_tolerance) {
    return Bad(
        fmt::format("robot.lift_height {:.3f} is {:.3f} m from the nearest lift level, "
                    "more than {}",
                    r.lift_height(), best, limits.lift_tolerance));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<world::Measurement> RobotFromProto(const v1::Observation& observation,
                                                  const world::Workspace& workspace,
                                                  const ObservationLimits& limits) {
  if (!observation.has_robot()) return Bad("observation.robot is required");
  world::Measurement m;
  if (absl::Status s = MatchConfiguration(observation.robot(), workspace, limits, &m.config);
      !s.ok()) {
    return s;
  }
  switch (observation.robot().last_action_outcome()) {
    case v1::ACTION_OUTCOME_UNSPECIFIED:
      m.last_action_outcome = world::ActionOutcome::kUnspecified;
      break;
    case v1::ACTION_OUTCOME_SUCCEEDED:
      m.last_action_outcome = world::ActionOutcome::kSucceeded;
      break;
    case v1::ACTION_OUTCOME_FAILED:
      m.last_action_outcome = world::ActionOutcome::kFailed;
      break;
    case v1::ACTION_OUTCOME_NOT_EXECUTED:
      m.last_action_outcome = world::ActionOutcome::kNotExecuted;
      break;
    default:
      return Bad(fmt::format("robot.last_action_outcome = {}, unknown",
                             static_cast<int>(observation.robot().last_action_outcome())));
  }
  return m;
}

absl::StatusOr<world::Measurement> FromProto(const v1::Observation& observation,
                                             const world::Workspace& workspace,
                                             const ObservationLimits& limits) {
  if (observation.has_sensor_frame()) {
    return absl::InvalidArgumentError(
        "a sensor frame goes through the session's perception pipeline, not this conversion "
        "(SensorFrameFromProto)");
  }
  if (!observation.has_measurements()) {
    return Bad("observation needs `measurements` (or a sensor frame)");
  }
  auto robot = RobotFromProto(observation, workspace, limits);
  if (!robot.ok()) return robot.status();
  world::Measurement m = *std::move(robot);
  const v1::ObjectMeasurements& ms = observation.measurements();
  if (!ms.has_camera_pose_in_map() || !IsFinite(ms.camera_pose_in_map())) {
    return Bad("measurements.camera_pose_in_map is required and must be finite");
  }
  // Checked like a sensor frame's; the model sees with the robot model's camera.
  if (auto in =
          IntrinsicsFromProto(ms.intrinsics(), workspace.robot.camera, "measurements.intrinsics");
      !in.ok()) {
    return in.status();
  }
  if (ms.objects_size() > limits.max_objects) {
    return Bad(fmt::format("measurements.objects has {} objects, at most {}", ms.objects_size(),
                           limits.max_objects));
  }
  for (int i = 0; i < ms.objects_size(); ++i) {
    const v1::ObjectMeasurement& o = ms.objects(i);
    if (!o.has_box()) return Bad(fmt::format("measurements.objects[{}].box is required", i));
    auto box = BoxFromProto(o.box(), fmt::format("measurements.objects[{}].box", i));
    if (!box.ok()) return box.status();
    if (o.visible_octants() > 0xFFu) {
      return Bad(fmt::format("measurements.objects[{}].visible_octants = {:#x}, 8 bits at most", i,
                             o.visible_octants()));
    }
    auto probability = [&](double v, const char* name) -> absl::Status {
      if (!(v >= 0.0 && v <= 1.0)) {
        return Bad(fmt::format("measurements.objects[{}].{} = {}, must be in [0, 1]", i, name, v));
      }
      return absl::OkStatus();
    };
    if (absl::Status s = probability(o.detection_probability(), "detection_probability"); !s.ok()) {
      return s;
    }
    if (absl::Status s = probability(o.moveability(), "moveability"); !s.ok()) return s;
    for (const auto& [name, score] : o.class_scores()) {
      if (!(score >= 0.0 && score <= 1.0)) {
        return Bad(
            fmt::format("measurements.objects[{}].class_scores['{}'] = {}, must be in "
                        "[0, 1]",
                        i, name, score));
      }
    }
    world::MeasuredObject mo;
    mo.track_id = o.track_id();
    mo.box = *box;
    mo.visible_octants = o.visible_octants();
    mo.detection_probability = o.detection_probability();
    mo.moveability = o.moveability();
    m.objects.push_back(mo);
  }
  return m;
}

}  // namespace ferret::server
