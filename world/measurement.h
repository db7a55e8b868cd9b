// What the robot measured in one view: its configuration, how its last action went, and the
// objects it saw (boxes, visible octants, detector score, move-ability). Perception produces
// it from sensor frames, the wire API carries it for robots that perceive on board, and the
// object-search session consumes it (planner/object_search/search_session.h).
#pragma once

#include <cstdint>
#include <vector>

#include "world/geometry.h"
#include "world/workspace.h"

namespace ferret::world {

enum class ActionOutcome { kUnspecified, kSucceeded, kFailed, kNotExecuted };

struct MeasuredObject {
  std::uint64_t track_id = 0;  // the robot's id, 0 when it does not track
  Box box;
  std::uint32_t visible_octants = 0;
  double detection_probability = 0.0;  // the detector's score that this is the target
  double moveability = 0.0;            // r_move
};

struct Measurement {
  Configuration config;  // the configuration the robot is in now
  ActionOutcome last_action_outcome = ActionOutcome::kUnspecified;
  std::vector<MeasuredObject> objects;
  // Tracks that ended since the last measurement because their object is gone: taken away
  // with the object the robot removed (perception had seen it as part of that object, or
  // inside its box), or found to be a part of another tracked object. The session treats their
  // objects as removed. Ids it does not know are ignored.
  std::vector<std::uint64_t> gone_track_ids;
};

}  // namespace ferret::world
