// Domain scene types -> the wire API, for clients that start from a scene file (ferret-sim,
// ferret-bench, the tests): the workspace and robot of a session config, measurements as
// observations, and the server's actions back as the world's ActionChoice.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "ferret/v1/action.pb.h"
#include "ferret/v1/observation.pb.h"
#include "ferret/v1/session.pb.h"
#include "planner/object_search/search_session.h"
#include "sim/measurement_world.h"
#include "sim/scene.h"

namespace ferret::client {

// The workspace, robot and target size of `scene`; planner, options and budget left unset.
v1::SessionConfig SessionConfigFor(const sim::Scene& scene);

// A measurement taken in configuration m.config of `workspace`, as the robot reports it: the
// configuration's base pose, head angles and lift height, the camera pose in the map, and the
// objects. `last_action_id` is the id of the action this observation follows (0 at first).
v1::Observation ToObservation(const world::Measurement& m, const world::Workspace& workspace,
                              std::uint64_t last_action_id);

// The server's action as `world` executes it. *track is the scene's track id (index + 1) of
// the object a remove/declare takes hold of, MeasurementWorld::TrackAt of the action's box (0
// for a declaration of the unseen guess, or a box over nothing still standing).
planner::object_search::ActionChoice FromProto(const v1::Action& action,
                                               const sim::MeasurementWorld& world,
                                               std::uint64_t* track);

}  // namespace ferret::client

namespace ferret::client {

// The wire value of a planner's name as the tools spell it (a row of
// planner/object_search/planner_variant.h, e.g. "gpomcp_ucb1" -> PLANNER_KIND_GPOMCP_UCB1);
// false for a name with no wire value.
bool PlannerKindFromName(std::string_view name, v1::PlannerKind* out);
// The other way: the tools' name of a wire value ("gpomcp_ucb1"); "default" for UNSPECIFIED or
// a value the enum does not have.
std::string PlannerNameFromKind(v1::PlannerKind kind);

// "move_base front", "move_head left", "move_lift high", "remove object 3", "declare object 4",
// "declare guess", or "none".
std::string ActionName(const v1::Action& action, const world::Workspace& workspace);

}  // namespace ferret::client
