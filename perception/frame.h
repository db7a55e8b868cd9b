// Frame: one sensor frame as the pipeline takes it: the cloud in the camera's optical frame, the
// optional colour image on the same grid, the intrinsics, where the camera sat on the robot and
// where the robot's localization put the base.
#pragma once

#include <optional>

#include <Eigen/Geometry>

#include "perception/image.h"
#include "perception/point_cloud.h"
#include "world/camera.h"
#include "world/geometry.h"

namespace ferret::perception {

// A planar pose of the robot base in the map frame.
struct Pose2D {
  double x = 0.0, y = 0.0, yaw = 0.0;

  Eigen::Isometry3d ToIsometry() const;
};

struct Frame {
  PointCloud cloud;            // camera optical frame, metres
  std::optional<Image> image;  // BGR; when set, the size of an organized cloud
  world::Intrinsics intrinsics;
  Eigen::Isometry3d camera_in_base = Eigen::Isometry3d::Identity();
  Pose2D base_estimate;  // the robot's localization, map frame
};

}  // namespace ferret::perception
