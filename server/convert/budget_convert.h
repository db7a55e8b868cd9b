// ferret.v1.PlanningBudget -> the budget a step plans with.
#pragma once

#include <cstdint>

#include "absl/status/statusor.h"
#include "ferret/v1/action.pb.h"
#include "server/convert/session_config_convert.h"

namespace ferret::server {

struct StepBudget {
  double seconds = 0.0;           // 0: no time limit of its own (the call's deadline still holds)
  std::uint64_t simulations = 0;  // 0: no simulation limit
};

// The request's budget, or the session's default (`domain`) when it names neither seconds nor
// simulations. INVALID_ARGUMENT for seconds that are not finite or negative, or beyond
// `limits` (CheckBudget).
absl::StatusOr<StepBudget> FromProto(const v1::PlanningBudget& budget, const DomainConfig& domain,
                                     const InputLimits& limits = {});

}  // namespace ferret::server
