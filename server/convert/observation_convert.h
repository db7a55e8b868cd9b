// ferret.v1.Observation (the measurement form) -> world::Measurement.
//
// The robot reports its continuous state; the session plans over the workspace's discrete
// configurations, so the base pose, head angles and lift height are matched to the nearest
// stand-off pose, head preset and lift level. A state too far from every configuration is
// refused: the robot did not go where it was sent, and planning as if it had would mislead.
#pragma once

#include "absl/status/statusor.h"
#include "ferret/v1/observation.pb.h"
#include "planner/object_search/search_session.h"
#include "world/workspace.h"

namespace ferret::server {

struct ObservationLimits {
  double base_tolerance = 0.5;   // metres from the nearest stand-off pose
  double angle_tolerance = 0.5;  // radians from the nearest head preset (pan and tilt)
  double lift_tolerance = 0.1;   // metres from the nearest lift level
  int max_objects = 256;
};

// INVALID_ARGUMENT for a NaN or infinite number anywhere, probabilities outside [0, 1],
// octant masks above 8 bits, non-positive box extents, too many objects, a missing camera pose
// or a robot state far from every configuration. Sensor frames are refused here: they go
// through SensorFrameFromProto and the session's perception pipeline.
absl::StatusOr<world::Measurement> FromProto(const v1::Observation& observation,
                                             const world::Workspace& workspace,
                                             const ObservationLimits& limits = {});

// The robot part alone (configuration matched as above, the last action's outcome), with no
// objects: what a sensor frame's measurement starts from.
absl::StatusOr<world::Measurement> RobotFromProto(const v1::Observation& observation,
                                                  const world::Workspace& workspace,
                                                  const ObservationLimits& limits = {});

}  // namespace ferret::server
