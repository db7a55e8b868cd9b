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

// A PNG heat map of `belief.grid` (OpenCV's inferno colour map over the probabilities scaled
// to their maximum, row 0 at the top = largest y) with each non-removed object's footprint
// drawn on it (white; the most likely object green). `scale` pixels per cell side.
// INTERNAL when encoding fails.
absl::StatusOr<std::string> RenderBeliefPng(const v1::Belief& belief, int scale = 1);

}  // namespace ferret::server
