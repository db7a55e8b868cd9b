#include "server/session/step_override.h"

#include "server/convert/action_convert.h"

namespace ferret::server {

namespace os = planner::object_search;

AppliedAction ApplyOverride(const v1::Action& override_action, const os::ActionChoice& planned,
                            os::SearchSession& domain) {
  AppliedAction out{planned, false, absl::OkStatus()};
  if (override_action.kind_case() == v1::Action::KIND_NOT_SET) return out;
  auto target = OverrideFromProto(override_action, domain);
  absl::StatusOr<os::ActionChoice> applied =
      target.ok() ? domain.OverrideLastAction(target->first, target->second)
                  : absl::StatusOr<os::ActionChoice>(target.status());
  if (applied.ok()) {
    out.choice = *applied;
    out.overridden = true;
  } else {
    out.dropped = applied.status();
  }
  return out;
}

}  // namespace ferret::server
