#include "planner/object_search/geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ferret::planner::object_search {

Eigen::Vector3d Box::ToMap(const Eigen::Vector3d& p) const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return center + Eigen::Vector3d(c * p.x() - s * p.y(), s * p.x() + c * p.y(), p.z());
}

Eigen::Vector3d Box::ToBox(const Eigen::Vector3d& p) const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  const Eigen::Vector3d d = p - center;
  return {c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z()};
}

bool Box::Contains(const Eigen::Vector3d& p, double margin) const {
  const Eigen::Vector3d q = ToBox(p);
  const Eigen::Vector3d h = extents * 0.5 + Eigen::Vector3d::Constant(margin);
  return std::abs(q.x()) <= h.x() && std::abs(q.y()) <= h.y() && std::abs(q.z()) <= h.z();
}

bool Box::FootprintContains(double x, double y) const {
  const Eigen::Vector3d q = ToBox({x, y, center.z()});
  return std::abs(q.x()) <= extents.x() * 0.5 && std::abs(q.y()) <= extents.y() * 0.5;
}

Eigen::Vector3d OctantCenter(const Box& box, int octant) {
  const Eigen::Vector3d q(((octant & 1) ? 0.25 : -0.25) * box.extents.x(),
                          ((octant & 2) ? 0.25 : -0.25) * box.extents.y(),
                          ((octant & 4) ? 0.25 : -0.25) * box.extents.z());
  return box.ToMap(q);
}

bool RayHitsBox(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double max_t,
                const Box& box, double* t_enter) {
  const Eigen::Vector3d o = box.ToBox(origin);
  const double c = std::cos(box.yaw), s = std::sin(box.yaw);
  const Eigen::Vector3d d(c * direction.x() + s * direction.y(),
                          -s * direction.x() + c * direction.y(), direction.z());
  const Eigen::Vector3d h = box.extents * 0.5;
  double t0 = 0.0, t1 = max_t;
  for (int axis = 0; axis < 3; ++axis) {
    if (std::abs(d[axis]) < 1e-12) {
      if (std::abs(o[axis]) > h[axis]) return false;
      continue;
    }
    const double inv = 1.0 / d[axis];
    double near = (-h[axis] - o[axis]) * inv;
    double far = (h[axis] - o[axis]) * inv;
    if (near > far) std::swap(near, far);
    t0 = std::max(t0, near);
    t1 = std::min(t1, far);
    if (t0 > t1) return false;
  }
  if (t0 <= 0.0 && t1 >= max_t) {
    // The whole segment is inside the box (origin inside): counts as a hit at 0.
    if (t_enter != nullptr) *t_enter = 0.0;
    return true;
  }
  if (t_enter != nullptr) *t_enter = t0;
  return t0 < max_t;
}

bool Camera::Project(const Eigen::Vector3d& p, double* u, double* v, double* depth) const {
  const Eigen::Vector3d q = map_to_camera_ * p;
  if (q.z() <= 1e-9) return false;
  *u = intrinsics_.fx * q.x() / q.z() + intrinsics_.cx;
  *v = intrinsics_.fy * q.y() / q.z() + intrinsics_.cy;
  *depth = q.z();
  return true;
}

bool Camera::InFrustum(const Eigen::Vector3d& p) const {
  double u, v, depth;
  if (!Project(p, &u, &v, &depth)) return false;
  return depth >= intrinsics_.min_range && depth <= intrinsics_.max_range && u >= 0.0 && v >= 0.0 &&
         u < intrinsics_.width && v < intrinsics_.height;
}

}  // namespace ferret::planner::object_search
