#include "world/camera.h"

#include <cmath>

namespace ferret::world {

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

double Camera::ProjectedPixels(const Box& box) const {
  const Eigen::Vector3d q = map_to_camera_ * box.center;
  if (q.z() <= 1e-9) return 0.0;
  const Eigen::Vector3d ray = (box.center - position()).normalized();
  const double c = std::cos(box.yaw), s = std::sin(box.yaw);
  const Eigen::Vector3d& e = box.extents;
  const double area = std::abs(c * ray.x() + s * ray.y()) * e.y() * e.z() +
                      std::abs(-s * ray.x() + c * ray.y()) * e.x() * e.z() +
                      std::abs(ray.z()) * e.x() * e.y();
  return area * intrinsics_.fx * intrinsics_.fy / (q.z() * q.z());
}

}  // namespace ferret::world
