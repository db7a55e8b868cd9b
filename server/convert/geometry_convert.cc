#include "server/convert/geometry_convert.h"

#include <cmath>

#include <fmt/format.h>

namespace ferret::server {

bool IsFinite(const v1::Vector3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

absl::StatusOr<world::Intrinsics> IntrinsicsFromProto(const v1::CameraIntrinsics& ci,
                                                      const world::Intrinsics& defaults,
                                                      std::string_view field) {
  for (const double v : {ci.fx(), ci.fy(), ci.cx(), ci.cy(), ci.min_range(), ci.max_range()}) {
    if (!std::isfinite(v)) {
      return absl::InvalidArgumentError(fmt::format("{} must be finite", field));
    }
  }
  if (ci.fx() < 0 || ci.fy() < 0 || ci.min_range() < 0 || ci.max_range() < 0) {
    return absl::InvalidArgumentError(fmt::format("{} fx, fy and ranges must be >= 0", field));
  }
  world::Intrinsics in = defaults;
  if (ci.width() != 0) in.width = static_cast<int>(ci.width());
  if (ci.height() != 0) in.height = static_cast<int>(ci.height());
  if (ci.fx() > 0) in.fx = ci.fx();
  if (ci.fy() > 0) in.fy = ci.fy();
  if (ci.fx() > 0 || ci.cx() != 0) in.cx = ci.cx();
  if (ci.fy() > 0 || ci.cy() != 0) in.cy = ci.cy();
  if (ci.min_range() > 0) in.min_range = ci.min_range();
  if (ci.max_range() > 0) in.max_range = ci.max_range();
  if (!(in.max_range > in.min_range)) {
    return absl::InvalidArgumentError(fmt::format("{}.max_range = {} must exceed min_range = {}",
                                                  field, in.max_range, in.min_range));
  }
  return in;
}

bool IsFinite(const v1::Pose& p) {
  const v1::Quaternion& q = p.orientation();
  return IsFinite(p.position()) && std::isfinite(q.w()) && std::isfinite(q.x()) &&
         std::isfinite(q.y()) && std::isfinite(q.z());
}

absl::StatusOr<world::Box> BoxFromProto(const v1::OrientedBox& b, std::string_view field) {
  if (!IsFinite(b.center()) || !std::isfinite(b.yaw()) || !IsFinite(b.extents())) {
    return absl::InvalidArgumentError(fmt::format("{} must be finite", field));
  }
  world::Box box;
  box.center = {b.center().x(), b.center().y(), b.center().z()};
  box.yaw = b.yaw();
  box.extents = {b.extents().x(), b.extents().y(), b.extents().z()};
  if ((box.extents.array() <= 0.0).any()) {
    return absl::InvalidArgumentError(fmt::format("{}.extents must all be > 0", field));
  }
  return box;
}

void BoxToProto(const world::Box& b, v1::OrientedBox* out) {
  out->mutable_center()->set_x(b.center.x());
  out->mutable_center()->set_y(b.center.y());
  out->mutable_center()->set_z(b.center.z());
  out->set_yaw(b.yaw);
  out->mutable_extents()->set_x(b.extents.x());
  out->mutable_extents()->set_y(b.extents.y());
  out->mutable_extents()->set_z(b.extents.z());
}

}  // namespace ferret::server
