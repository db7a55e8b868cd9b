// The geometry messages of ferret.v1 (geometry.proto) <-> the planner's types, with the checks
// every converter needs (finite numbers, positive extents). One place, so that a box is
// validated and written the same way in configs, observations, actions and beliefs.
#pragma once

#include <string_view>

#include "absl/status/statusor.h"
#include "ferret/v1/geometry.pb.h"
#include "world/camera.h"
#include "world/geometry.h"

namespace ferret::server {

bool IsFinite(const v1::Vector3& v);
bool IsFinite(const v1::Pose& p);

// `defaults` with the fields `intrinsics` sets (a zero field takes the default; cx and cy are
// taken with fx and fy). INVALID_ARGUMENT naming `field` for numbers that are not finite,
// negative focal lengths or ranges, or a max_range not beyond min_range.
absl::StatusOr<world::Intrinsics> IntrinsicsFromProto(const v1::CameraIntrinsics& intrinsics,
                                                      const world::Intrinsics& defaults,
                                                      std::string_view field);

// INVALID_ARGUMENT naming `field` for non-finite numbers or extents that are not all > 0.
absl::StatusOr<world::Box> BoxFromProto(const v1::OrientedBox& box, std::string_view field);
void BoxToProto(const world::Box& box, v1::OrientedBox* out);

}  // namespace ferret::server
