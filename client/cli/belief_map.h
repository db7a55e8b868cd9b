// The belief as text, for `ferret belief` and `ferret watch`: the same map as the belief
// picture (server/convert/belief_picture.h) in characters. The grid's P(target) per cell as a
// ramp (or ANSI grey backgrounds), furniture outlines as '#', every object as a letter at its
// centre, base poses as their digits with '@' where the robot stood for the last observation,
// and below it the legend: which letter is which object with its P(target), the most likely
// and the declared one, each support level's share of the guess, and the object table. Pure
// functions from protos to text, testable without a server.
#pragma once

#include <string>

#include "ferret/v1/action.pb.h"
#include "ferret/v1/belief.pb.h"
#include "ferret/v1/scene.pb.h"

namespace ferret::client::cli {

struct BeliefMapOptions {
  int max_cols = 80;     // characters across (terminal cells count as twice as tall as wide)
  int max_rows = 0;      // rows of the map at most; 0: as many as max_cols gives
  bool colour = false;   // ANSI grey backgrounds for the heat instead of the ramp
  bool compact = false;  // objects listed on a few lines instead of a table (ferret watch)
};

// `last_action`: the session's last (unset before the first step), for the declared object.
std::string BeliefMap(const v1::Belief& belief, const v1::Workspace& workspace,
                      const v1::Action& last_action, const BeliefMapOptions& options);

}  // namespace ferret::client::cli
