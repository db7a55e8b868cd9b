#include "server/convert/plan_stats_convert.h"

#include <algorithm>
#include <vector>

#include "server/convert/action_convert.h"

namespace ferret::server {

namespace os = planner::object_search;

v1::PlanStats ToProto(const os::SessionStep& st, double queue_seconds, double budget_seconds,
                      std::uint64_t budget_simulations) {
  v1::PlanStats p;
  p.set_simulations_fresh(st.plan.simulations);
  p.set_simulations_replayed(st.replayed);
  p.set_simulations_inherited(st.inherited_visits);
  p.set_tree_nodes(st.plan.tree_nodes);
  p.set_max_depth(static_cast<std::uint32_t>(std::max(0, st.plan.max_depth)));
  p.set_planning_seconds(st.plan.elapsed_seconds);
  p.set_replay_seconds(st.replay_seconds);
  p.set_belief_update_seconds(st.update_seconds);
  p.set_queue_seconds(queue_seconds);
  double used = 0.0;
  if (budget_seconds > 0.0) used = std::max(used, st.plan.elapsed_seconds / budget_seconds);
  if (budget_simulations > 0) {
    used = std::max(
        used, static_cast<double>(st.plan.simulations) / static_cast<double>(budget_simulations));
  }
  p.set_budget_used(std::clamp(used, 0.0, 1.0));
  p.set_particles(static_cast<std::uint32_t>(st.particles));
  p.set_expected_value(st.plan.expected_value);
  p.set_node_budget_reached(st.plan.node_budget_reached);
  p.set_termination(std::string(planner::ToString(st.plan.termination)));
  p.set_new_objects(static_cast<std::uint32_t>(st.new_objects));
  return p;
}

v1::StepReply ToStepReply(const std::string& session_id, const os::SearchSession& domain,
                          std::uint64_t sequence, std::uint64_t action_id,
                          const os::ActionChoice& choice, bool overridden,
                          const os::SessionStep& step, double queue_seconds, double budget_seconds,
                          std::uint64_t budget_simulations) {
  v1::StepReply reply;
  reply.set_session_id(session_id);
  reply.set_sequence(sequence);
  *reply.mutable_action() = ToProto(choice, domain, action_id);
  reply.mutable_action()->set_overridden(overridden);
  *reply.mutable_stats() = ToProto(step, queue_seconds, budget_seconds, budget_simulations);
  v1::BeliefSummary* summary = reply.mutable_belief();
  summary->set_objects(static_cast<std::uint32_t>(domain.objects().size()));
  const std::vector<double> p = domain.TargetProbabilities();
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p[i] > summary->best_target_probability()) {
      summary->set_best_target_probability(p[i]);
      summary->set_best_object_id(domain.objects()[i].id);
    }
  }
  return reply;
}

}  // namespace ferret::server
