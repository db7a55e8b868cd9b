// The operator's override of a step's action, applied in one place for a live step and for a
// step re-executed from its redo record.
#pragma once

#include "absl/status/status.h"
#include "ferret/v1/action.pb.h"
#include "planner/object_search/search_session.h"

namespace ferret::server {

struct AppliedAction {
  planner::object_search::ActionChoice choice;
  bool overridden = false;
  absl::Status dropped;  // why an override was not applied (OK when none was pending)
};

// `planned` when `override_action` names no action; otherwise that action, made the domain's
// last action (SearchSession::OverrideLastAction). An override that has become impossible (its
// object was removed meanwhile, an index out of range) is dropped: `planned` again, with the
// reason in `dropped`.
AppliedAction ApplyOverride(const v1::Action& override_action,
                            const planner::object_search::ActionChoice& planned,
                            planner::object_search::SearchSession& domain);

}  // namespace ferret::server
