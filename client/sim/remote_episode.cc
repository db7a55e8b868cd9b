#include "client/sim/remote_episode.h"

#include <chrono>

#include "client/convert/scene_convert.h"

namespace ferret::client {

namespace os = planner::object_search;

absl::StatusOr<std::unique_ptr<RemoteEpisode>> RemoteEpisode::Start(
    v1::Ferret::StubInterface* stub, const os::Scene& scene, const RemoteEpisodeOptions& options) {
  std::unique_ptr<RemoteEpisode> e(new RemoteEpisode());
  e->scene_ = scene;
  e->options_ = options;
  auto world = os::MeasurementWorld::Create(scene, options.world, options.world_seed);
  if (!world.ok()) return world.status();
  e->world_ = *std::move(world);
  v1::SessionConfig config = SessionConfigFor(scene);
  config.set_planner(options.planner);
  *config.mutable_planner_options() = options.planner_options;
  config.set_seed(options.session_seed);
  for (const auto& [k, v] : options.labels) (*config.mutable_labels())[k] = v;
  (*config.mutable_labels())["scene"] = scene.name;
  auto session = RobotSession::Create(stub, config, options.session, options.request_id);
  if (!session.ok()) return session.status();
  e->session_ = *std::move(session);
  e->rewards_ = e->session_->session().config().planner_options();
  e->result_.session_id = e->session_->id();
  return e;
}

absl::StatusOr<bool> RemoteEpisode::Advance() {
  if (result_.outcome != os::EpisodeOutcome::kRunning) return false;
  if (!pending_) {
    const os::Measurement m = world_->Observe();
    last_detections_ = static_cast<int>(m.objects.size());
    pending_ = ToObservation(m, scene_.workspace, last_action_id_);
  }
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<v1::StepReply> reply = session_->Step(*pending_, options_.budget);
  result_.reconnects = session_->reconnects();
  if (!reply.ok()) return reply.status();
  result_.step_seconds_total +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  pending_.reset();
  last_reply_ = *reply;
  const v1::PlanStats& st = reply->stats();
  result_.planning_seconds_total += st.planning_seconds();
  result_.queue_seconds_total += st.queue_seconds();
  result_.fresh_simulations += st.simulations_fresh();
  result_.replayed_histories += st.simulations_replayed();
  const v1::Action& action = reply->action();
  if (action.kind_case() == v1::Action::KIND_NOT_SET) {
    result_.outcome = os::EpisodeOutcome::kOutOfSteps;
    return false;
  }
  last_action_id_ = action.action_id();
  std::uint64_t track = 0;
  const os::ActionChoice choice = FromProto(action, scene_, &track);
  world_->Execute(choice, track);
  ++result_.steps;
  result_.actions.push_back(ActionName(action, scene_.workspace));
  // The reward of what really happened, with the session's rewards and discount.
  double reward = rewards_.reward_step();
  if (world_->outcome() == os::EpisodeOutcome::kFound) reward = rewards_.reward_declare();
  if (world_->outcome() == os::EpisodeOutcome::kWrongDeclaration) {
    reward = -rewards_.reward_declare();
  }
  if (choice.kind == os::ObjectSearchModel::Kind::kRemove &&
      world_->last_outcome() == os::ActionOutcome::kFailed) {
    reward += rewards_.reward_failed_remove();
  }
  result_.discounted_reward += discount_ * reward;
  discount_ *= rewards_.discount();
  if (world_->outcome() != os::EpisodeOutcome::kRunning) {
    result_.outcome = world_->outcome();
    return false;
  }
  if (action.done()) {
    result_.outcome = os::EpisodeOutcome::kOutOfSteps;
    return false;
  }
  return true;
}

absl::Status RemoteEpisode::Run() {
  while (true) {
    absl::StatusOr<bool> more = Advance();
    if (!more.ok()) return more.status();
    if (!*more) return absl::OkStatus();
  }
}

absl::Status RemoteEpisode::Reconnect(v1::Ferret::StubInterface* stub) {
  const std::uint64_t next = session_->next_sequence();
  auto session = RobotSession::Attach(stub, result_.session_id, options_.session);
  if (!session.ok()) return session.status();
  session_ = *std::move(session);
  session_->ResumeAt(next);
  return absl::OkStatus();
}

}  // namespace ferret::client
