// ferret.v1.SessionConfig <-> the domain's Workspace and SessionOptions.
//
// The proto's zero values mean "the default" (service.proto, versioning rules); FromProto
// applies the defaults of planner/object_search (SessionOptions, ModelOptions, the named robot
// model) and Complete() writes the values in force back into a config, so that a Session
// reports what it really runs with.
#pragma once

#include <string_view>

#include "absl/status/statusor.h"
#include "ferret/v1/session.pb.h"
#include "planner/object_search/search_session.h"
#include "server/convert/input_limits.h"
#include "world/workspace.h"

namespace ferret::server {

struct DomainConfig {
  world::Workspace workspace;
  planner::object_search::SessionOptions options;
  double default_budget_seconds = 1.0;
  std::uint64_t default_budget_simulations = 0;
};

// Every field checked: INVALID_ARGUMENT names the first bad field and its rule (NaN, out of
// range, unknown robot or furniture kind, an invalid workspace, beyond one of `limits`, named
// "limit NAME = VALUE"). The target images are not used by measurement sessions and only
// counted/size-checked here.
absl::StatusOr<DomainConfig> FromProto(const v1::SessionConfig& config,
                                       const InputLimits& limits = {});

// A budget (`field`: its name in messages): INVALID_ARGUMENT for seconds that are not finite
// or negative, or beyond `limits`' max_budget_seconds / max_budget_simulations.
absl::Status CheckBudget(const v1::PlanningBudget& budget, std::string_view field,
                         const InputLimits& limits);

// `config` with the defaults in force filled in (planner kind, options, default budget).
// Precondition: FromProto(config) is OK.
v1::SessionConfig Complete(const v1::SessionConfig& config, const DomainConfig& domain);

// The planner variant of a wire value, by name (planner_variant.h); UNSPECIFIED is gpomcp.
// INVALID_ARGUMENT for a wire value without a row.
absl::StatusOr<planner::object_search::PlannerKind> FromProto(v1::PlannerKind kind);
// The wire value of a variant (every row has one; UNSPECIFIED were one missing).
v1::PlannerKind ToProto(planner::object_search::PlannerKind kind);

}  // namespace ferret::server
