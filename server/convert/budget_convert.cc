#include "server/convert/budget_convert.h"

#include <cmath>

#include <fmt/format.h>

namespace ferret::server {

absl::StatusOr<StepBudget> FromProto(const v1::PlanningBudget& budget, const DomainConfig& domain,
                                     const InputLimits& limits) {
  if (absl::Status s = CheckBudget(budget, "budget", limits); !s.ok()) return s;
  StepBudget b{budget.seconds(), budget.simulations()};
  if (b.seconds == 0.0 && b.simulations == 0) {
    b.seconds = domain.default_budget_seconds;
    b.simulations = domain.default_budget_simulations;
  }
  return b;
}

}  // namespace ferret::server
