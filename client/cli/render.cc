#include "client/cli/render.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <fmt/format.h>

#include "client/convert/scene_convert.h"

namespace ferret::client::cli {
namespace {

std::string Age(double seconds) {
  if (seconds < 0) seconds = 0;
  if (seconds < 120) return fmt::format("{:.0f}s", seconds);
  if (seconds < 7200) return fmt::format("{:.0f}m", seconds / 60);
  if (seconds < 172800) return fmt::format("{:.0f}h", seconds / 3600);
  return fmt::format("{:.0f}d", seconds / 86400);
}

std::string Labels(const v1::SessionConfig& c) {
  std::vector<std::string> parts;
  for (const auto& [k, v] : c.labels()) parts.push_back(fmt::format("{}={}", k, v));
  std::sort(parts.begin(), parts.end());
  return parts.empty() ? "-" : fmt::format("{}", fmt::join(parts, ","));
}

}  // namespace

std::string StateName(v1::SessionState s) {
  switch (s) {
    case v1::SESSION_STATE_WAITING:
      return "waiting";
    case v1::SESSION_STATE_PLANNING:
      return "planning";
    case v1::SESSION_STATE_PAUSED:
      return "paused";
    case v1::SESSION_STATE_DONE:
      return "done";
    case v1::SESSION_STATE_CLOSED:
      return "closed";
    case v1::SESSION_STATE_RESTORING:
      return "restoring";
    case v1::SESSION_STATE_FAILED:
      return "failed";
    default:
      return "unknown";
  }
}

std::string DescribeAction(const v1::Action& a) {
  std::string text;
  switch (a.kind_case()) {
    case v1::Action::kMoveBase:
      text = fmt::format("move_base {} ({:.2f}, {:.2f})", a.move_base().index(),
                         a.move_base().target().x(), a.move_base().target().y());
      break;
    case v1::Action::kMoveHead:
      text = fmt::format("move_head {} (pan {:.2f}, tilt {:.2f})", a.move_head().index(),
                         a.move_head().pan(), a.move_head().tilt());
      break;
    case v1::Action::kMoveLift:
      text = fmt::format("move_lift {} ({:.2f} m)", a.move_lift().index(), a.move_lift().height());
      break;
    case v1::Action::kRemoveObject:
      text = fmt::format("remove object {}", a.remove_object().object_id());
      break;
    case v1::Action::kDeclareTarget:
      text = a.declare_target().object_id() == 0
                 ? fmt::format("declare guess (p {:.2f})", a.declare_target().probability())
                 : fmt::format("declare object {} (p {:.2f})", a.declare_target().object_id(),
                               a.declare_target().probability());
      break;
    case v1::Action::KIND_NOT_SET:
      return "-";
  }
  if (a.overridden()) text += " [override]";
  return text;
}

std::string SessionTable(const std::vector<v1::Session>& sessions, bool wide, double now) {
  std::string out;
  if (wide) {
    out += fmt::format("{:<28} {:<9} {:<11} {:>5} {:>7} {:<10} {:>5} {:<28} {:>20} {:>8} {}\n",
                       "ID", "STATE", "PLANNER", "STEPS", "OBJECTS", "OWNER", "AGE", "LAST ACTION",
                       "SEED", "NEXT SEQ", "LABELS");
  } else {
    out += fmt::format("{:<28} {:<9} {:<11} {:>5} {:>7} {:<10} {:>5} {}\n", "ID", "STATE",
                       "PLANNER", "STEPS", "OBJECTS", "OWNER", "AGE", "LAST ACTION");
  }
  for (const v1::Session& s : sessions) {
    const std::string owner = s.owner().empty() ? "-" : s.owner();
    const std::string base =
        fmt::format("{:<28} {:<9} {:<11} {:>5} {:>7} {:<10} {:>5} ", s.id(), StateName(s.state()),
                    PlannerNameFromKind(s.config().planner()), s.steps(), s.objects(), owner,
                    Age(now - s.created_at()));
    if (wide) {
      out += base + fmt::format("{:<28} {:>20} {:>8} {}\n", DescribeAction(s.last_action()),
                                s.seed(), s.next_sequence(), Labels(s.config()));
    } else {
      out += base + DescribeAction(s.last_action()) + "\n";
    }
  }
  return out;
}

std::string SessionDetails(const v1::Session& s, double now) {
  const v1::SessionConfig& c = s.config();
  const v1::PlannerOptions& p = c.planner_options();
  std::string out;
  out += fmt::format("Session:     {}\n", s.id());
  out += fmt::format("Owner:       {}\n", s.owner().empty() ? "-" : s.owner());
  out += fmt::format("State:       {}{}\n", StateName(s.state()),
                     s.outcome() == v1::SESSION_OUTCOME_UNSPECIFIED
                         ? ""
                         : " (" + v1::SessionOutcome_Name(s.outcome()).substr(16) + ")");
  out += fmt::format("Created:     {} ago, last step {} ago\n", Age(now - s.created_at()),
                     Age(now - s.updated_at()));
  out += fmt::format("Planner:     {} (seed {}, {} particles, node budget {})\n",
                     PlannerNameFromKind(c.planner()), s.seed(), p.particles(), p.node_budget());
  out += fmt::format("Budget:      {} s, {} simulations per step (default)\n",
                     c.default_budget().seconds(), c.default_budget().simulations());
  out += fmt::format("Robot:       {}, {} base poses, {} head presets, {} lift levels\n",
                     c.robot().name(), c.workspace().base_poses_size(),
                     c.workspace().head_presets_size(), c.workspace().lift_levels_size());
  out += fmt::format("Progress:    {} of {} steps, {} objects, next sequence {}\n", s.steps(),
                     p.max_steps(), s.objects(), s.next_sequence());
  out += fmt::format("Last action: {}\n", DescribeAction(s.last_action()));
  out += fmt::format("Labels:      {}\n", Labels(c));
  return out;
}

std::string WatchScreen(const v1::Session& s, const std::vector<v1::SessionEvent>& steps,
                        double now) {
  std::string out =
      fmt::format("ferret watch {}   {}   step {}   objects {}   ({} ago)\n\n", s.id(),
                  StateName(s.state()), s.steps(), s.objects(), Age(now - s.updated_at()));
  out += fmt::format("{:>4}  {:<34} {:>4} {:>6} {:>9} {:>9} {:>7} {:>7}\n", "STEP", "ACTION",
                     "SEEN", "BEST P", "FRESH", "REPLAYED", "PLAN S", "QUEUE S");
  for (const v1::SessionEvent& e : steps) {
    const v1::PlanStats& st = e.step().stats();
    out += fmt::format("{:>4}  {:<34} {:>4} {:>6.2f} {:>9} {:>9} {:>7.3f} {:>7.3f}\n",
                       e.step().sequence(), DescribeAction(e.step().action()), e.detected_objects(),
                       e.best_target_probability(), st.simulations_fresh(),
                       st.simulations_replayed(), st.planning_seconds(), st.queue_seconds());
  }
  if (s.state() == v1::SESSION_STATE_DONE || s.state() == v1::SESSION_STATE_CLOSED) {
    out += fmt::format("\nsession {}.\n", StateName(s.state()));
  }
  return out;
}

}  // namespace ferret::client::cli
