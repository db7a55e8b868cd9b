// What the step log records of a step, shared by a live step and its re-execution: the wall
// clock as the store keeps it, the outcome of a final action, and the one-line summary of what
// the robot observed.
#pragma once

#include <string>

#include "ferret/v1/session.pb.h"
#include "planner/object_search/search_session.h"

namespace ferret::server {

// Seconds since the Unix epoch.
double UnixNow();

// DECLARED for a declaration, STEP_LIMIT for any other final action.
v1::SessionOutcome OutcomeOf(const planner::object_search::ActionChoice& choice);

// "base B, head H, lift L; N objects (K new); best p = P".
std::string ObservationSummary(const planner::object_search::Measurement& m,
                               const planner::object_search::SessionStep& step,
                               const planner::object_search::Workspace& workspace);

}  // namespace ferret::server
