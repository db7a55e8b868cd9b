// The belief as RViz markers (visualization_msgs/MarkerArray), in namespaces one can toggle:
//   "objects"   one CUBE per known object, from blue (P(target) 0) to red (1); removed ones grey
//   "labels"    each object's id and P(target) as text above it
//   "declared"  the declared object's box, green and slightly larger (absent before a
//               declaration)
//   "guess"     the guessed target's distribution: a CUBE_LIST of grid cells on their support
//               surfaces, more opaque where more likely
//   "base_poses" an ARROW per base pose of the workspace
// Every call first deletes the markers of the call before (DELETEALL), so objects that left
// the belief leave the display.
#pragma once

#include <string>

#include <ros/time.h>
#include <visualization_msgs/MarkerArray.h>

#include "client/ros/core/bridge_types.h"

namespace ferret::client::ros_bridge {

visualization_msgs::MarkerArray BeliefMarkers(const BeliefView& belief,
                                              const std::string& map_frame, const ros::Time& stamp);

}  // namespace ferret::client::ros_bridge
