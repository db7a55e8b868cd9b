// Wire PointCloud (ferret.v1.PointCloud) -> perception::PointCloud, with every check the wire
// contract states. Errors are absl statuses: INVALID_ARGUMENT for a malformed cloud,
// RESOURCE_EXHAUSTED above the limits. Nothing is partially converted on error.
#pragma once

#include "absl/status/statusor.h"
#include "ferret/v1/observation.pb.h"
#include "perception/point_cloud.h"

namespace ferret::server {

// Bytes per point of an encoding; 0 for ENCODING_UNSPECIFIED or an unknown value.
std::size_t BytesPerPoint(ferret::v1::PointCloud::Encoding encoding);

absl::StatusOr<perception::PointCloud> FromProto(const ferret::v1::PointCloud& wire,
                                                 const perception::CloudLimits& limits);

}  // namespace ferret::server
