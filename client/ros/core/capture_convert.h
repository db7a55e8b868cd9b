// The middleware-neutral values of bridge_types.h to and from the wire API: a captured frame
// as the observation a robot sends, the server's reply as a planned step, a planned step back
// as the action it was (for a simulated executive), a belief as what to draw. Pure
// functions, testable without a server.
#pragma once

#include <cstdint>

#include "client/ros/core/bridge_types.h"
#include "ferret/v1/belief.pb.h"
#include "ferret/v1/observation.pb.h"
#include "ferret/v1/service.pb.h"
#include "world/workspace.h"

namespace ferret::client::ros_bridge {

// The observation of `capture`: its robot state and its sensor frame (the depth image as it
// is when the capture has one, MONO16_MM or F32_M, else the cloud, organized when the capture
// is; the BGR8 image when it has one). The quaternion goes on the wire as given (the server
// normalises it).
v1::Observation ToObservation(const SensorCapture& capture);

// The other way, for a simulated robot that publishes what it would send: the observation
// must carry a sensor frame with an XYZ_F32 cloud or a MONO16_MM or F32_M depth image (others
// give an empty capture) and a BGR8 image or none. ToObservation(ToCapture(o)) == o for such
// an observation.
SensorCapture ToCapture(const v1::Observation& observation);

// The reply's action with the names of `workspace`, the belief summary and the server's
// seconds of the step.
PlannedStep ToPlannedStep(const v1::StepReply& reply, const world::Workspace& workspace);

// The action a planned step came from (what an executive that takes wire actions executes).
v1::Action ToAction(const PlannedStep& step);

// The objects of `belief`, the guess cells with P(target) >= min_probability (on each support
// level), the workspace's base poses and the declared object.
BeliefView ToBeliefView(const v1::Belief& belief, const world::Workspace& workspace,
                        std::uint64_t declared_object_id, double min_probability);

}  // namespace ferret::client::ros_bridge
