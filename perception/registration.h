// Scan matching (appendix B): aligns a frame to the known static map (the furniture and the
// floor) starting from the robot's reported base pose, and reports the corrected pose.
//
// The robot moves in the plane, so only (x, y, yaw) are estimated; height, roll and pitch come
// from its kinematics. The method is point-to-plane ICP on a voxel-downsampled cloud (PCL's
// VoxelGrid) against the map's exact surfaces: each point's correspondence is the closest point
// on the closest furniture box, and only correspondences on vertical faces (the ones that say
// anything about x, y and yaw) enter the Gauss-Newton step; the correspondence distance shrinks
// over `max_distances`. A direction the view cannot observe (for example along a single wall)
// keeps the reported value: the step is damped, never guessed, and only its part along the
// observed directions is kept.
//
// When the furniture alone cannot fix the pose, the objects already in the fused map serve as
// landmarks (the paper's alignment of a frame to the fused map) in a second attempt: a point
// closer to a landmark than to the furniture contributes its point-to-point residual in x and
// y. Only then: landmarks carry the fused map's own errors, the furniture does not.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "perception/frame.h"
#include "world/geometry.h"

namespace ferret::perception {

struct RegistrationOptions {
  bool enabled = true;
  double voxel_size = 0.02;                                      // metres, the downsampling leaf
  std::vector<double> max_distances = {0.15, 0.08, 0.04, 0.02};  // per stage, metres
  int iterations_per_stage = 8;
  int min_correspondences = 50;  // fewer: the reported pose is kept, `converged` is false
  // Metres: a larger correction is refused (the reported pose is kept); about three standard
  // deviations of a working localizer.
  double max_correction = 0.15;
  // The view must constrain every direction: the smallest eigenvalue of the normal equations
  // per correspondence (a dimensionless share for x and y) at least this, else `converged` is
  // false (for example only the front face of a table is in view: y is not observable).
  double min_information = 0.003;
  // A view that leaves a direction open still corrects the directions it observes (the pose
  // is then the reported one only along the open directions, and `converged` stays false).
  bool correct_observed_directions = true;

  absl::Status Validate() const;
};

struct RegistrationResult {
  // The corrected base pose; when not converged, corrected only along the observed directions
  // (see the options).
  Pose2D pose;
  bool converged = false;
  int observed_directions = 0;  // of (x, y, yaw), by the normal equations' eigenvectors
  double fitness = 0.0;         // fraction of points within the last stage's distance of the map
  double rmse = 0.0;            // metres, over those points
  int correspondences = 0;      // on vertical faces, in the last iteration
  double information = 0.0;     // the smallest eigenvalue per correspondence, see the options
  int iterations = 0;
  bool used_landmarks = false;
};

// Map-frame points with a nearest-neighbour index (a hash grid), built once per frame.
class Landmarks {
 public:
  explicit Landmarks(const std::vector<Eigen::Vector3d>& points);
  ~Landmarks();
  Landmarks(const Landmarks&) = delete;
  Landmarks& operator=(const Landmarks&) = delete;
  bool empty() const { return size_ == 0; }
  // The nearest landmark within `max_distance` of `p`.
  bool Nearest(const Eigen::Vector3d& p, double max_distance, Eigen::Vector3d* q) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::size_t size_ = 0;
};

// `points_in_base`: the frame's valid points in the base frame. `furniture`: the static map's
// boxes; the floor is the plane z = 0 when `floor` is true.
RegistrationResult RegisterToMap(const std::vector<Eigen::Vector3d>& points_in_base,
                                 const std::vector<world::Box>& furniture, bool floor,
                                 const Pose2D& initial, const RegistrationOptions& options,
                                 const Landmarks* landmarks = nullptr);

// Downsamples `points` with a voxel grid of `leaf` metres (one centroid per voxel).
std::vector<Eigen::Vector3d> Downsample(const std::vector<Eigen::Vector3d>& points, double leaf);

}  // namespace ferret::perception
