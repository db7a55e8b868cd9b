// Oriented boxes and visibility (appendix C): an upright box per cluster, and which of its
// octants the current view shows.
//
// The footprint is the minimum-area rectangle of the cluster's points seen from above
// (OpenCV's rotating calipers), more accurate for box-like objects than PCA, whose axes follow
// the point density of the visible faces; the height runs from the support plane (or the lowest
// point) to the highest point. Yaw is reported in (-pi/4, pi/4] with the extents swapped to
// match: a box is the same box turned by a quarter.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "perception/point_cloud.h"
#include "perception/segmentation.h"
#include "world/camera.h"
#include "world/geometry.h"

namespace ferret::perception {

// The upright box of `points` (map frame, z up). `support_height` NaN: from the lowest point.
world::Box FitBox(const std::vector<Eigen::Vector3d>& points, double support_height);

// A frame whose z axis is the plane's normal and whose origin lies on the plane: points
// expressed in it stand upright on z = 0 (for clouds of unknown surroundings).
Eigen::Isometry3d PlaneAlignedFrame(const Plane& plane);

struct VisibilityOptions {
  double depth_tolerance = 0.015;  // metres: a point is seen when the frame's depth agrees
  int min_points_per_octant = 3;
};

// Octants (bit i for octant i, as in ObjectMeasurement.visible_octants) with at least
// `min_points_per_octant` of `points` (the object's map-frame points) seen in the organized
// camera-frame `cloud` taken by `camera`: they project into the image and the measured depth
// there agrees with theirs (not occluded, not out of range). `seen_pixels`, when not null,
// receives the pixel indices of those points.
std::uint32_t VisibleOctants(const world::Box& box, const std::vector<Eigen::Vector3d>& points,
                             const world::Camera& camera, const PointCloud& cloud,
                             const VisibilityOptions& options,
                             std::vector<int>* seen_pixels = nullptr);

}  // namespace ferret::perception
