#include "perception/object_box.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <opencv2/imgproc.hpp>

namespace ferret::perception {

world::Box FitBox(const std::vector<Eigen::Vector3d>& points, double support_height) {
  world::Box box;
  if (points.empty()) return box;
  std::vector<cv::Point2f> xy;
  xy.reserve(points.size());
  double top = -1e18, bottom = 1e18;
  for (const auto& p : points) {
    xy.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
    top = std::max(top, p.z());
    bottom = std::min(bottom, p.z());
  }
  if (std::isfinite(support_height)) bottom = std::min(bottom, support_height);
  const cv::RotatedRect r = cv::minAreaRect(xy);
  double yaw = r.angle * std::numbers::pi / 180.0;
  double ex = r.size.width, ey = r.size.height;
  while (yaw > std::numbers::pi / 4) {
    yaw -= std::numbers::pi / 2;
    std::swap(ex, ey);
  }
  while (yaw <= -std::numbers::pi / 4) {
    yaw += std::numbers::pi / 2;
    std::swap(ex, ey);
  }
  box.center = Eigen::Vector3d(r.center.x, r.center.y, (top + bottom) / 2.0);
  box.yaw = yaw;
  box.extents =
      Eigen::Vector3d(std::max(ex, 1e-3), std::max(ey, 1e-3), std::max(top - bottom, 1e-3));
  return box;
}

Eigen::Isometry3d PlaneAlignedFrame(const Plane& plane) {
  const Eigen::Vector3d z = plane.normal.normalized();
  const Eigen::Vector3d helper =
      std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = (helper - helper.dot(z) * z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d to_plane = Eigen::Isometry3d::Identity();
  to_plane.linear().row(0) = x;
  to_plane.linear().row(1) = y;
  to_plane.linear().row(2) = z;
  // A point p on the plane has z.p = -d: shift so that it lands on z = 0.
  to_plane.translation() = Eigen::Vector3d(0.0, 0.0, plane.d);
  return to_plane;
}

std::uint32_t VisibleOctants(const world::Box& box, const std::vector<Eigen::Vector3d>& points,
                             const world::Camera& camera, const PointCloud& cloud,
                             const VisibilityOptions& options, std::vector<int>* seen_pixels) {
  if (!cloud.organized()) return 0;
  std::array<int, world::kOctants> counts{};
  const int w = static_cast<int>(cloud.width), h = static_cast<int>(cloud.height);
  for (const Eigen::Vector3d& p : points) {
    double u = 0, v = 0, depth = 0;
    if (!camera.Project(p, &u, &v, &depth)) continue;
    const int iu = static_cast<int>(std::lround(u)), iv = static_cast<int>(std::lround(v));
    if (iu < 0 || iv < 0 || iu >= w || iv >= h) continue;
    const int pixel = iv * w + iu;
    const float measured = cloud.points[static_cast<std::size_t>(pixel)].z();
    if (!std::isfinite(measured) || std::abs(measured - depth) > options.depth_tolerance) continue;
    const Eigen::Vector3d local = box.ToBox(p);
    const int octant =
        (local.x() >= 0 ? 1 : 0) + (local.y() >= 0 ? 2 : 0) + (local.z() >= 0 ? 4 : 0);
    ++counts[static_cast<std::size_t>(octant)];
    if (seen_pixels != nullptr) seen_pixels->push_back(pixel);
  }
  std::uint32_t mask = 0;
  for (int i = 0; i < world::kOctants; ++i) {
    if (counts[static_cast<std::size_t>(i)] >= options.min_points_per_octant) mask |= 1u << i;
  }
  return mask;
}

}  // namespace ferret::perception
