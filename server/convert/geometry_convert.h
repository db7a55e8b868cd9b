// The geometry messages of ferret.v1 (geometry.proto) <-> the planner's types, with the checks
// every converter needs (finite numbers, positive extents). One place, so that a box is
// validated and written the same way in configs, observations, actions and beliefs.
#pragma once

#include <string_view>

#include "absl/status/statusor.h"
#include "ferret/v1/geometry.pb.h"
#include "world/geometry.h"

namespace ferret::server {

bool IsFinite(const v1::Vector3& v);
bool IsFinite(const v1::Pose& p);

// INVALID_ARGUMENT naming `field` for non-finite numbers or extents that are not all > 0.
absl::StatusOr<world::Box> BoxFromProto(const v1::OrientedBox& box, std::string_view field);
void BoxToProto(const world::Box& box, v1::OrientedBox* out);

}  // namespace ferret::server
