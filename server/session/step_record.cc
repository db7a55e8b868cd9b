#include "server/session/step_record.h"

#include <chrono>
#include <cstddef>

#include <fmt/format.h>

namespace ferret::server {

namespace os = planner::object_search;

double UnixNow() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

v1::SessionOutcome OutcomeOf(const os::ActionChoice& choice) {
  return choice.kind == os::ObjectSearchModel::Kind::kDeclare ||
                 choice.kind == os::ObjectSearchModel::Kind::kDeclareGuess
             ? v1::SESSION_OUTCOME_DECLARED
             : v1::SESSION_OUTCOME_STEP_LIMIT;
}

std::string ObservationSummary(const os::Measurement& m, const os::SessionStep& st,
                               const os::Workspace& w) {
  std::string s = fmt::format("base {}, head {}, lift {}; {} objects ({} new); best p = {:.3f}",
                              w.base_poses[static_cast<std::size_t>(m.config.base)].name,
                              w.head_presets[static_cast<std::size_t>(m.config.head)].name,
                              w.lift_levels[static_cast<std::size_t>(m.config.lift)].name,
                              m.objects.size(), st.new_objects, st.best_target_probability);
  if (st.left_out_objects > 0) {
    s += fmt::format("; {} new objects left out (a session holds at most {})", st.left_out_objects,
                     os::kMaxObjects);
  }
  if (st.avoided_revisit) {
    s += fmt::format(
        "; {} steps changed no probability: the planner's move back to a view of "
        "them was replaced by its best other action",
        st.quiet_steps);
  }
  return s;
}

}  // namespace ferret::server
