// The session's decoded action <-> ferret.v1.Action.
#pragma once

#include <cstdint>
#include <utility>

#include "absl/status/statusor.h"
#include "ferret/v1/action.pb.h"
#include "planner/object_search/search_session.h"

namespace ferret::server {

// The action with everything the robot needs to execute it without a lookup: target poses,
// the object's box, a grasp pose (the top centre of the box, gripper pointing down) and a place
// pose (beside the workspace bounds, in +x, at the same height). A declaration of the guessed
// target (an object never seen) has object_id 0 and the box of the grid world's most likely
// cell. `action_id` is the session's counter.
v1::Action ToProto(const planner::object_search::ActionChoice& choice,
                   const planner::object_search::SearchSession& session, std::uint64_t action_id);

// An operator's override as the session's (kind, index): INVALID_ARGUMENT for an empty
// action, an index out of range or an object id the session does not know.
absl::StatusOr<std::pair<planner::object_search::ObjectSearchModel::Kind, int>> OverrideFromProto(
    const v1::Action& action, const planner::object_search::SearchSession& session);

}  // namespace ferret::server
