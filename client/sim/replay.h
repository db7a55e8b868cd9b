// Replaying a recorded episode (recording.h) through a real ferretd: a new session with the
// recording's config, then each frame in order as the next observation, whatever the planner
// answers (the frames are what the robot saw then; the planner's actions are not executed).
// Each observation echoes the session's last action id; it reports the recorded outcome of the
// last action when the planner's last answer is the action the recording's robot executed
// then (same kind and pose, preset, level or object), and no outcome otherwise. With the
// recording run's planner, seed and simulation budget, a replay therefore follows that run.
#pragma once

#include <functional>
#include <string>

#include "absl/status/status.h"
#include "client/robot_session.h"
#include "client/sim/recording.h"
#include "ferret/v1/service.grpc.pb.h"

namespace ferret::client {

struct ReplayOptions {
  v1::PlannerKind planner = v1::PLANNER_KIND_GPOMCP;
  v1::PlanningBudget budget;  // per frame; zero: the session default
  std::uint64_t session_seed = 0;
  RobotSessionOptions session;
};

// Calls `each(frame_index, reply)` after every frame (from 0). Stops early, OK, when the session
// is done (a declaration or its step limit). `session_id` (optional) gets the session's id as
// soon as it exists.
absl::Status ReplayRecording(v1::Ferret::StubInterface* stub, const Recording& recording,
                             const ReplayOptions& options,
                             const std::function<void(int, const v1::StepReply&)>& each,
                             std::string* session_id = nullptr);

}  // namespace ferret::client
