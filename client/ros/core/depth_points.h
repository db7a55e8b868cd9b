// The organized points a depth image shows, for adapters whose robot publishes depth images
// rather than clouds. Compiles as C++17 (the ROS 1 adapter includes it).
#pragma once

#include <vector>

#include "client/ros/core/bridge_types.h"

namespace ferret::client::ros_bridge {

// Metres per pixel, row-major, camera.width x camera.height; 0, negative or non-finite depth
// gives no point (NaN). x = (u - cx) z / fx, y = (v - cy) z / fy in the optical frame, pixel
// centres at integer u, v. Empty when depth.size() != width * height or a focal length is not
// positive.
std::vector<float> PointsFromDepth(const std::vector<float>& depth, const CameraModel& camera);

}  // namespace ferret::client::ros_bridge
