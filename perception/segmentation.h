// Segmentation (appendix C): crop to the workspace, remove the support surfaces, cluster what
// stands on them into objects.
//
// Support removal fits a plane perpendicular to the up axis (PCL's SACMODEL_PERPENDICULAR_PLANE)
// near each known support height (a table top, every shelf board) within that furniture's
// footprint, and removes the plane and everything under it there; without a workspace the
// dominant plane of the cloud is removed instead (real data, unknown furniture).
// Clustering is Euclidean cluster extraction (PCL's definition: connected components of
// points within `cluster_tolerance`), computed on a hash grid, with no upper size (PCL drops
// clusters above its maximum instead of splitting them). On the workspace's supports
// (SegmentObjects) a cluster wider than a gripper opens is checked for touching objects
// (cluster_split.h); elsewhere a cluster wider than `max_object_size` is clustered again with
// half the tolerance, so that touching objects are separated rather than lost.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "perception/cluster_split.h"
#include "world/workspace.h"

namespace ferret::perception {

struct SegmentationOptions {
  double crop_margin = 0.0;        // metres beyond the workspace bounds that are kept
  double plane_search = 0.03;      // metres around a support height searched for its plane
  double plane_threshold = 0.008;  // RANSAC inlier distance
  double above_plane = 0.010;      // points this close above the plane belong to it
  // Points this close to a piece of furniture's sides or underside (a shelf board's front
  // edge, a table's side) are furniture: depth noise there made thin objects along the edge.
  double furniture_margin = 0.015;
  double plane_max_angle = 0.087;    // radians between the plane's normal and the up axis
  double cluster_tolerance = 0.012;  // metres between neighbours of one object
  int min_cluster_points = 40;
  // Metres, footprint diagonal: larger clusters are split (not by SegmentObjects, see above).
  double max_object_size = 0.5;
  int ransac_iterations = 200;
  SplitOptions split;  // touching objects in one cluster (SegmentObjects only)

  absl::Status Validate() const;
};

struct Cluster {
  std::vector<Eigen::Vector3d> points;
  std::vector<int> indices;     // into the input
  double support_height = 0.0;  // the plane it stands on (map z), NaN when unknown
};

struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit
  double d = 0.0;                                     // normal . p + d = 0
  int inliers = 0;
};

// Objects on the workspace's supports, from map-frame points.
absl::StatusOr<std::vector<Cluster>> SegmentObjects(const std::vector<Eigen::Vector3d>& map_points,
                                                    const world::Workspace& workspace,
                                                    const SegmentationOptions& options);

// Objects in a cloud of unknown surroundings: the dominant plane (perpendicular to `up` when
// given) and what lies beyond it from `viewpoint` are removed, the rest is clustered.
// FAILED_PRECONDITION when no plane is found.
absl::StatusOr<std::vector<Cluster>> SegmentOnDominantPlane(
    const std::vector<Eigen::Vector3d>& points, const std::optional<Eigen::Vector3d>& up,
    const Eigen::Vector3d& viewpoint, const SegmentationOptions& options, Plane* plane_out);

// Euclidean clusters of `points` (indices into it), split as the file comment says.
std::vector<std::vector<int>> EuclideanClusters(const std::vector<Eigen::Vector3d>& points,
                                                const SegmentationOptions& options);

}  // namespace ferret::perception
