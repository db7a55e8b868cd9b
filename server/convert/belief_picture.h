// The belief picture (GetBelief's PNG, `ferret belief --png`, `ferret-sim --belief-png`): a
// map of the workspace in metres, with axes and a colour bar of P(target) per cell of the grid
// world, the furniture's footprints, every known object outlined with its id and P(target)
// (the most likely one green, removed ones grey, the declared one cyan and thick), the robot's
// base poses (numbered; the one of the last observation filled, with its heading) and a title
// saying which step it shows. With several support levels (shelves) one panel per level
// follows the all-levels panel, each with its share of the guess; every panel uses the same
// colour scale.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "ferret/v1/action.pb.h"
#include "ferret/v1/belief.pb.h"
#include "ferret/v1/scene.pb.h"

namespace ferret::server {

// `belief` with its levels' log-odds (NaN marks a cell without that level: drawn grey);
// `last_action` the session's last answer (unset before the first step), for the declared
// object. `scale`: pixels per grid cell side, raised so that a panel is at least 480 pixels
// across. INVALID_ARGUMENT when the grid's sizes disagree, INTERNAL when encoding fails.
absl::StatusOr<std::string> RenderBeliefPicture(const v1::Belief& belief,
                                                const v1::Workspace& workspace,
                                                const v1::Action& last_action, int scale);

}  // namespace ferret::server
