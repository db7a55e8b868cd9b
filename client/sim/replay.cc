#include "client/sim/replay.h"

namespace ferret::client {
namespace {

bool SameAction(const v1::Action& a, const v1::Action& b) {
  if (a.kind_case() != b.kind_case()) return false;
  switch (a.kind_case()) {
    case v1::Action::kMoveBase:
      return a.move_base().index() == b.move_base().index();
    case v1::Action::kMoveHead:
      return a.move_head().index() == b.move_head().index();
    case v1::Action::kMoveLift:
      return a.move_lift().index() == b.move_lift().index();
    case v1::Action::kRemoveObject:
      return a.remove_object().object_id() == b.remove_object().object_id();
    case v1::Action::kDeclareTarget:
      return a.declare_target().object_id() == b.declare_target().object_id();
    default:
      return false;
  }
}

}  // namespace

absl::Status ReplayRecording(v1::Ferret::StubInterface* stub, const Recording& recording,
                             const ReplayOptions& options,
                             const std::function<void(int, const v1::StepReply&)>& each,
                             std::string* session_id) {
  v1::SessionConfig config = recording.config;
  config.set_planner(options.planner);
  config.set_seed(options.session_seed);
  auto session = RobotSession::Create(stub, config, options.session);
  if (!session.ok()) return session.status();
  if (session_id != nullptr) *session_id = (*session)->id();
  std::uint64_t last_action_id = 0;
  v1::Action last;
  for (std::size_t k = 0; k < recording.frames.size(); ++k) {
    v1::Observation o = recording.frames[k];
    o.mutable_robot()->set_last_action_id(last_action_id);
    const bool same =
        k > 0 && k - 1 < recording.answered.size() && SameAction(last, recording.answered[k - 1]);
    if (!same) o.mutable_robot()->clear_last_action_outcome();
    auto reply = (*session)->Step(o, options.budget);
    if (!reply.ok()) return reply.status();
    each(static_cast<int>(k), *reply);
    last_action_id = reply->action().action_id();
    last = reply->action();
    if (reply->action().done() || reply->action().kind_case() == v1::Action::KIND_NOT_SET) break;
  }
  return absl::OkStatus();
}

}  // namespace ferret::client
