#include "server/convert/budget_convert.h"

#include <cmath>

#include <fmt/format.h>

namespace ferret::server {

absl::StatusOr<StepBudget> FromProto(const v1::PlanningBudget& budget, const DomainConfig& domain) {
  StepBudget b{budget.seconds(), budget.simulations()};
  if (!std::isfinite(b.seconds) || b.seconds < 0.0 || b.seconds > 600.0) {
    return absl::InvalidArgumentError(
        fmt::format("budget.seconds = {}, must be in [0, 600]", b.seconds));
  }
  if (b.simulations > 100'000'000) {
    return absl::InvalidArgumentError(
        fmt::format("budget.simulations = {}, at most 100,000,000", b.simulations));
  }
  if (b.seconds == 0.0 && b.simulations == 0) {
    b.seconds = domain.default_budget_seconds;
    b.simulations = domain.default_budget_simulations;
  }
  return b;
}

}  // namespace ferret::server
