// ferret.v1.SensorFrame -> perception::Frame, with every check the wire contract states: the
// cloud (encoding, sizes, limits) or the depth image it is made from, the image (decodable, the
// organized cloud's size), finite intrinsics of the cloud's size, a finite camera pose with a unit
// quaternion, the robot state matched to a configuration as for measurements.
#pragma once

#include "absl/status/statusor.h"
#include "ferret/v1/observation.pb.h"
#include "perception/frame.h"
#include "perception/image.h"
#include "perception/point_cloud.h"
#include "planner/object_search/search_session.h"
#include "server/convert/observation_convert.h"
#include "world/workspace.h"

namespace ferret::server {

struct SensorObservation {
  world::Measurement measurement;  // configuration and outcome, no objects yet
  perception::Frame frame;
};

// INVALID_ARGUMENT naming the field (RESOURCE_EXHAUSTED for a cloud beyond `cloud_limits`).
// Zero intrinsics take the robot model's camera. Nothing is partially converted on error.
absl::StatusOr<SensorObservation> SensorFrameFromProto(const v1::Observation& observation,
                                                       const world::Workspace& workspace,
                                                       const ObservationLimits& limits,
                                                       const perception::CloudLimits& cloud_limits,
                                                       const perception::ImageLimits& image_limits);

// One wire depth image back-projected through `intrinsics` (perception/depth_image.h), with
// the same checks; errors name sensor_frame.depth.
absl::StatusOr<perception::PointCloud> DepthFromProto(const v1::DepthImage& depth,
                                                      const world::Intrinsics& intrinsics,
                                                      const perception::CloudLimits& limits);

// One wire image (ferret.v1.Image) decoded, with the same checks.
absl::StatusOr<perception::Image> ImageFromProto(const v1::Image& image,
                                                 const perception::ImageLimits& limits);

}  // namespace ferret::server
