// The depth image of organized points, for a node that publishes a capture as a depth camera's
// driver would (the simulated robot). Compiles as C++17 (the ROS 1 adapter includes it).
#pragma once

#include <cstdint>
#include <vector>

namespace ferret::client::ros_bridge {

// The z of each point of `xyz` (3 floats per point) in millimetres, as a 16UC1 image holds
// it: 0 where the point is invalid or beyond 65.535 m, the same values the direct client's
// depth frames carry (client::DepthMillimetres). Empty when xyz.size() is not a multiple of 3.
std::vector<std::uint16_t> DepthMillimetresOf(const std::vector<float>& xyz);

}  // namespace ferret::client::ros_bridge
