#include "client/ros/core/depth_points.h"

#include "client/sensor_frame_packing.h"

namespace ferret::client::ros_bridge {

std::vector<std::uint16_t> DepthMillimetresOf(const std::vector<float>& xyz) {
  if (xyz.size() % 3 != 0) return {};
  std::vector<std::uint16_t> mm(xyz.size() / 3);
  for (std::size_t i = 0; i < mm.size(); ++i) mm[i] = DepthMillimetres(xyz[3 * i + 2]);
  return mm;
}

}  // namespace ferret::client::ros_bridge
