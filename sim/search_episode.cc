#include "sim/search_episode.h"

#include <algorithm>

namespace ferret::sim {

absl::StatusOr<SearchEpisodeResult> RunSearchEpisode(
    const Scene& scene, const planner::object_search::SessionOptions& session_options,
    const WorldOptions& world_options, const EpisodeBudget& budget, std::uint64_t seed,
    const EpisodeTrace& trace) {
  auto world = MeasurementWorld::Create(scene, world_options, seed * 2 + 1);
  if (!world.ok()) return world.status();
  auto session =
      planner::object_search::SearchSession::Create(scene.workspace, session_options, seed * 2 + 2);
  if (!session.ok()) return session.status();
  SearchEpisodeResult r;
  const planner::object_search::ModelOptions& mo = (*session)->options().model;
  double discount = 1.0;
  while (true) {
    const world::Measurement m = (*world)->Observe();
    const planner::StopCondition stop =
        budget.seconds > 0 ? planner::StopCondition::Seconds(budget.seconds)
                           : planner::StopCondition::Simulations(budget.simulations);
    auto st = (*session)->Step(m, stop);
    if (!st.ok()) return st.status();
    r.planning_seconds += st->plan.elapsed_seconds;
    r.replay_seconds += st->replay_seconds;
    r.fresh_simulations += st->plan.simulations;
    r.replayed_histories += st->replayed;
    r.max_objects = std::max(r.max_objects, static_cast<int>((*session)->objects().size()));
    if (st->action.action == planner::kNoAction) break;
    std::uint64_t track = 0;
    if (st->action.object_id != 0) {
      track = (*session)->objects()[static_cast<std::size_t>(st->action.index)].track_id;
    }
    (*world)->Execute(st->action, track);
    ++r.steps;
    // The reward the session's model assigns to what really happened.
    double reward = mo.reward_step;
    if ((*world)->outcome() == EpisodeOutcome::kFound) reward = mo.reward_declare;
    if ((*world)->outcome() == EpisodeOutcome::kWrongDeclaration) reward = -mo.reward_declare;
    if (st->action.kind == planner::object_search::ObjectSearchModel::Kind::kRemove &&
        (*world)->last_outcome() == world::ActionOutcome::kFailed) {
      reward += mo.reward_failed_remove;
    }
    r.discounted_reward += discount * reward;
    discount *= mo.discount;
    if (trace) trace(*st, **session);
    if ((*world)->outcome() != EpisodeOutcome::kRunning) break;
    if (st->action.done || (*session)->done()) break;
  }
  r.outcome = (*world)->outcome() == EpisodeOutcome::kRunning ? EpisodeOutcome::kOutOfSteps
                                                              : (*world)->outcome();
  return r;
}

}  // namespace ferret::sim
