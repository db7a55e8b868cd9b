// The session's belief -> ferret.v1.Belief (grid world, objects with target probabilities).
#pragma once

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "ferret/v1/belief.pb.h"
#include "planner/object_search/search_session.h"

namespace ferret::server {

// Grid probabilities always, log-odds always (the caller strips them when not asked for), no
// PNG. Per-object octant log-odds are not tracked per object by the session and are left empty.
v1::Belief ToProto(const planner::object_search::SearchSession& session);

}  // namespace ferret::server
