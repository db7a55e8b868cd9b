// The pinhole camera: its intrinsics, its optical frame in the map frame, projection and the
// frustum test.
//
// Frames and units as in the wire API (ferret/v1/geometry.proto): metres, radians, right-handed
// map frame with z up; the camera's optical frame has z forward, x right, y down.
// All functions are pure and thread-safe.
#pragma once

#include <Eigen/Geometry>

#include "world/geometry.h"

namespace ferret::world {

// Pinhole intrinsics of an undistorted image.
struct Intrinsics {
  int width = 640;
  int height = 480;
  double fx = 554.0;  // 60 degree horizontal field of view at 640 px
  double fy = 554.0;
  double cx = 319.5;
  double cy = 239.5;
  double min_range = 0.3;
  double max_range = 4.0;
};

// A camera: its optical frame in the map frame, and its intrinsics.
class Camera {
 public:
  Camera() = default;
  Camera(const Eigen::Isometry3d& camera_to_map, const Intrinsics& intrinsics)
      : camera_to_map_(camera_to_map),
        map_to_camera_(camera_to_map.inverse()),
        intrinsics_(intrinsics) {}

  const Eigen::Isometry3d& camera_to_map() const { return camera_to_map_; }
  const Intrinsics& intrinsics() const { return intrinsics_; }
  Eigen::Vector3d position() const { return camera_to_map_.translation(); }
  // Whether map point `p` projects inside the image and lies within the valid depth range.
  bool InFrustum(const Eigen::Vector3d& p) const;
  // Pixel (u, v) and depth of map point `p`; false when behind the camera.
  bool Project(const Eigen::Vector3d& p, double* u, double* v, double* depth) const;
  // How many pixels `box` covers in the image when nothing hides it: its silhouette's area
  // seen along the ray to its centre (each face's area times the cosine to that ray), scaled
  // to the centre's depth. 0 when the centre is behind the camera. An estimate for boxes far
  // from the image's edge; it ignores perspective within the box and the image's borders.
  double ProjectedPixels(const Box& box) const;

 private:
  Eigen::Isometry3d camera_to_map_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d map_to_camera_ = Eigen::Isometry3d::Identity();
  Intrinsics intrinsics_;
};

}  // namespace ferret::world
