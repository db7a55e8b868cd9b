// A domain step's result -> the wire's PlanStats and StepReply.
#pragma once

#include <cstdint>
#include <string>

#include "ferret/v1/service.pb.h"
#include "planner/object_search/search_session.h"

namespace ferret::server {

// The step's planning statistics; `budget_used` is the larger of the time and simulation
// fractions of the budget (0 for a budget not given), clamped to [0, 1].
v1::PlanStats ToProto(const planner::object_search::SessionStep& step, double queue_seconds,
                      double budget_seconds, std::uint64_t budget_simulations);

// The reply to step `sequence` of session `session_id`: the chosen (or overridden) action as
// ToProto(ActionChoice) gives it with `action_id`, the statistics, and the belief summary of
// `domain` after the step (its object count and the most likely target).
v1::StepReply ToStepReply(const std::string& session_id,
                          const planner::object_search::SearchSession& domain,
                          std::uint64_t sequence, std::uint64_t action_id,
                          const planner::object_search::ActionChoice& choice, bool overridden,
                          const planner::object_search::SessionStep& step, double queue_seconds,
                          double budget_seconds, std::uint64_t budget_simulations);

}  // namespace ferret::server
