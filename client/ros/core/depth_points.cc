#include "client/ros/core/depth_points.h"

#include <cmath>
#include <limits>

namespace ferret::client::ros_bridge {

std::vector<float> PointsFromDepth(const std::vector<float>& depth, const CameraModel& k) {
  const std::size_t w = k.width, h = k.height;
  if (depth.size() != w * h || !(k.fx > 0) || !(k.fy > 0)) return {};
  std::vector<float> xyz(depth.size() * 3, std::numeric_limits<float>::quiet_NaN());
  for (std::size_t v = 0; v < h; ++v) {
    for (std::size_t u = 0; u < w; ++u) {
      const float z = depth[v * w + u];
      if (!std::isfinite(z) || z <= 0) continue;
      float* p = &xyz[(v * w + u) * 3];
      p[0] = static_cast<float>((static_cast<double>(u) - k.cx) * z / k.fx);
      p[1] = static_cast<float>((static_cast<double>(v) - k.cy) * z / k.fy);
      p[2] = z;
    }
  }
  return xyz;
}

}  // namespace ferret::client::ros_bridge
