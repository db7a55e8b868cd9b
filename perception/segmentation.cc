#include "perception/segmentation.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <pcl/ModelCoefficients.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "perception/euclidean_components.h"

namespace ferret::perception {

absl::Status SegmentationOptions::Validate() const {
  if (!(plane_search > 0) || !(plane_threshold > 0) || !(above_plane >= 0) ||
      !(plane_max_angle > 0) || !(cluster_tolerance > 0) || min_cluster_points < 1 ||
      !(max_object_size > 0) || ransac_iterations < 1 || !(crop_margin >= 0) ||
      !(furniture_margin >= 0)) {
    return absl::InvalidArgumentError(
        "SegmentationOptions: distances, angles and counts must be > 0 (crop_margin, "
        "above_plane and furniture_margin >= 0)");
  }
  return split.Validate();
}

namespace {

pcl::PointCloud<pcl::PointXYZ>::Ptr ToPcl(const std::vector<Eigen::Vector3d>& points,
                                          const std::vector<int>& subset) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(subset.size());
  for (int i : subset) {
    const auto& p = points[static_cast<std::size_t>(i)];
    cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                   static_cast<float>(p.z())));
  }
  return cloud;
}

// RANSAC plane through `subset`; perpendicular to `up` (within max_angle) when given.
std::optional<Plane> FitPlane(const std::vector<Eigen::Vector3d>& points,
                              const std::vector<int>& subset,
                              const std::optional<Eigen::Vector3d>& up,
                              const SegmentationOptions& options) {
  if (subset.size() < 3) return std::nullopt;
  // RANSAC on at most kMaxPlanePoints evenly spread points: the plane is as good, much faster.
  constexpr std::size_t kMaxPlanePoints = 4000;
  std::vector<int> sample;
  if (subset.size() > kMaxPlanePoints) {
    const std::size_t stride = subset.size() / kMaxPlanePoints + 1;
    for (std::size_t i = 0; i < subset.size(); i += stride) sample.push_back(subset[i]);
  }
  auto cloud = ToPcl(points, sample.empty() ? subset : sample);
  pcl::SACSegmentation<pcl::PointXYZ> sac;
  sac.setOptimizeCoefficients(true);
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setMaxIterations(options.ransac_iterations);
  sac.setDistanceThreshold(options.plane_threshold);
  if (up) {
    sac.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
    sac.setAxis(up->cast<float>());
    sac.setEpsAngle(options.plane_max_angle);
  } else {
    sac.setModelType(pcl::SACMODEL_PLANE);
  }
  sac.setInputCloud(cloud);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  sac.segment(inliers, coefficients);
  if (inliers.indices.size() < 3 || coefficients.values.size() != 4) return std::nullopt;
  Plane plane;
  plane.normal =
      Eigen::Vector3d(coefficients.values[0], coefficients.values[1], coefficients.values[2]);
  const double norm = plane.normal.norm();
  if (!(norm > 0)) return std::nullopt;
  plane.normal /= norm;
  plane.d = coefficients.values[3] / norm;
  plane.inliers = static_cast<int>(inliers.indices.size());
  return plane;
}

std::vector<std::vector<int>> ClusterSubset(const std::vector<Eigen::Vector3d>& points,
                                            const std::vector<int>& subset, double tolerance,
                                            const SegmentationOptions& options, int halvings) {
  std::vector<std::vector<int>> out;
  if (subset.size() < static_cast<std::size_t>(options.min_cluster_points)) return out;
  for (std::vector<int>& members : EuclideanComponents(points, subset, tolerance)) {
    if (members.size() < static_cast<std::size_t>(options.min_cluster_points)) continue;
    Eigen::Vector2d lo(1e18, 1e18), hi(-1e18, -1e18);
    for (int i : members) {
      lo = lo.cwiseMin(points[static_cast<std::size_t>(i)].head<2>());
      hi = hi.cwiseMax(points[static_cast<std::size_t>(i)].head<2>());
    }
    if ((hi - lo).norm() > options.max_object_size && halvings > 0) {
      auto parts = ClusterSubset(points, members, tolerance / 2.0, options, halvings - 1);
      for (auto& p : parts) out.push_back(std::move(p));
    } else {
      out.push_back(std::move(members));
    }
  }
  return out;
}

}  // namespace

std::vector<std::vector<int>> EuclideanClusters(const std::vector<Eigen::Vector3d>& points,
                                                const SegmentationOptions& options) {
  std::vector<int> all(points.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  return ClusterSubset(points, all, options.cluster_tolerance, options, 2);
}

absl::StatusOr<std::vector<Cluster>> SegmentObjects(const std::vector<Eigen::Vector3d>& map_points,
                                                    const world::Workspace& workspace,
                                                    const SegmentationOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  const Eigen::Vector3d lo = workspace.bounds_min.array() - options.crop_margin;
  const Eigen::Vector3d hi = workspace.bounds_max.array() + options.crop_margin;
  std::vector<bool> keep(map_points.size(), false);
  std::vector<double> support(map_points.size(), std::numeric_limits<double>::quiet_NaN());
  for (std::size_t i = 0; i < map_points.size(); ++i) {
    const Eigen::Vector3d& p = map_points[i];
    keep[i] = (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
  }
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  for (const world::Furniture& f : workspace.furniture) {
    const std::vector<double> heights = f.SupportHeights();
    // Inside this furniture's footprint, each point belongs to the highest support below it.
    for (std::size_t level = 0; level < heights.size(); ++level) {
      const double h = heights[level];
      const double next =
          level + 1 < heights.size() ? heights[level + 1] : std::numeric_limits<double>::infinity();
      std::vector<int> near;
      for (std::size_t i = 0; i < map_points.size(); ++i) {
        const Eigen::Vector3d& p = map_points[i];
        if (keep[i] && std::abs(p.z() - h) < options.plane_search &&
            f.box.FootprintContains(p.x(), p.y())) {
          near.push_back(static_cast<int>(i));
        }
      }
      double plane_z = h;
      if (auto plane = FitPlane(map_points, near, up, options); plane && plane->normal.z() != 0) {
        // z of the plane at the footprint's centre.
        const Eigen::Vector3d& c = f.box.center;
        plane_z =
            -(plane->d + plane->normal.x() * c.x() + plane->normal.y() * c.y()) / plane->normal.z();
        if (std::abs(plane_z - h) > options.plane_search) plane_z = h;
      }
      for (std::size_t i = 0; i < map_points.size(); ++i) {
        const Eigen::Vector3d& p = map_points[i];
        if (!keep[i] || !f.box.FootprintContains(p.x(), p.y())) continue;
        if (p.z() >= next - options.plane_search) continue;  // belongs to the level above
        // Below this level's plane: an object on a lower level, assigned there already.
        if (level > 0 && p.z() < h - options.plane_search) continue;
        if (p.z() < plane_z + options.above_plane) {
          keep[i] = false;
        } else {
          support[i] = plane_z;
        }
      }
    }
    // Whatever else is inside the furniture (a shelf's sides, a wall) is not an object, nor
    // what lies just beside or under a part of it (noise on a board's front edge). The grown
    // box does not reach above the part's top: objects stand there.
    std::vector<world::Box> parts = f.OccluderBoxes();
    for (world::Box& b : parts) {
      const double m = options.furniture_margin;
      b.extents += Eigen::Vector3d(2 * m, 2 * m, m);
      b.center.z() -= m / 2;
    }
    for (std::size_t i = 0; i < map_points.size(); ++i) {
      if (!keep[i]) continue;
      for (const world::Box& b : parts) {
        if (b.Contains(map_points[i], std::isnan(support[i]) ? 0.01 : 0.0)) keep[i] = false;
      }
    }
  }
  // Objects stand on something: points over no support (the floor, a wall) are dropped.
  std::vector<int> candidates;
  for (std::size_t i = 0; i < map_points.size(); ++i) {
    if (keep[i] && !std::isnan(support[i])) candidates.push_back(static_cast<int>(i));
  }
  // Touching objects are cut apart by SplitTouching, not by halving the tolerance: that broke a
  // wide board (an immovable wall of 70 cm) into movable-looking slivers.
  std::vector<std::vector<int>> parts;
  for (const auto& members :
       ClusterSubset(map_points, candidates, options.cluster_tolerance, options, 0)) {
    for (auto& p : SplitTouching(map_points, members, options.split)) parts.push_back(std::move(p));
  }
  std::vector<Cluster> out;
  for (auto& members : parts) {
    Cluster c;
    c.indices = std::move(members);
    double s = std::numeric_limits<double>::infinity();
    for (int i : c.indices) {
      c.points.push_back(map_points[static_cast<std::size_t>(i)]);
      s = std::min(s, support[static_cast<std::size_t>(i)]);
    }
    c.support_height = s;
    out.push_back(std::move(c));
  }
  return out;
}

absl::StatusOr<std::vector<Cluster>> SegmentOnDominantPlane(
    const std::vector<Eigen::Vector3d>& points, const std::optional<Eigen::Vector3d>& up,
    const Eigen::Vector3d& viewpoint, const SegmentationOptions& options, Plane* plane_out) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  std::vector<int> all(points.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  auto plane = FitPlane(points, all, up, options);
  if (!plane) return absl::FailedPreconditionError("no support plane found in the cloud");
  // Orient the normal towards the viewpoint: objects are on that side.
  if (plane->normal.dot(viewpoint) + plane->d < 0) {
    plane->normal = -plane->normal;
    plane->d = -plane->d;
  }
  if (plane_out != nullptr) *plane_out = *plane;
  std::vector<int> above;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (plane->normal.dot(points[i]) + plane->d > options.above_plane) {
      above.push_back(static_cast<int>(i));
    }
  }
  std::vector<Cluster> out;
  for (auto& members : ClusterSubset(points, above, options.cluster_tolerance, options, 2)) {
    Cluster c;
    c.indices = std::move(members);
    for (int i : c.indices) c.points.push_back(points[static_cast<std::size_t>(i)]);
    c.support_height = std::numeric_limits<double>::quiet_NaN();
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace ferret::perception
