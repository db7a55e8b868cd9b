#include "client/ros/core/search_bridge.h"

#include <fmt/format.h>

#include "client/connection.h"
#include "client/convert/scene_convert.h"
#include "client/robot_session.h"
#include "client/ros/core/capture_convert.h"
#include "sim/scene_yaml.h"

namespace ferret::client::ros_bridge {

absl::Status SearchBridgeOptions::Validate() const {
  if (server.empty()) return absl::InvalidArgumentError("server: empty (want HOST:PORT)");
  if (scene_file.empty()) {
    return absl::InvalidArgumentError("scene_file: empty (want the workspace's scene YAML)");
  }
  v1::PlannerKind kind;
  if (!planner.empty() && !PlannerKindFromName(planner, &kind)) {
    return absl::InvalidArgumentError(fmt::format("planner: unknown '{}'", planner));
  }
  if (!(budget_seconds >= 0)) {
    return absl::InvalidArgumentError(fmt::format("budget_seconds: {} < 0", budget_seconds));
  }
  if (!(step_timeout_seconds >= 0)) {
    return absl::InvalidArgumentError(
        fmt::format("step_timeout_seconds: {} < 0", step_timeout_seconds));
  }
  if (max_reconnects < 0) {
    return absl::InvalidArgumentError(fmt::format("max_reconnects: {} < 0", max_reconnects));
  }
  return absl::OkStatus();
}

struct SearchBridge::Impl {
  SearchBridgeOptions options;
  ConnectionOptions connection;
  sim::Scene scene;
  v1::SessionConfig base_config;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::Ferret::Stub> stub;
  std::unique_ptr<RobotSession> session;
  std::uint32_t steps = 0;
};

absl::StatusOr<std::unique_ptr<SearchBridge>> SearchBridge::Create(
    const SearchBridgeOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  auto scene = sim::LoadSceneFile(options.scene_file);
  if (!scene.ok()) return scene.status();
  impl->scene = *std::move(scene);
  impl->base_config = SessionConfigFor(impl->scene);
  if (!options.planner.empty()) {
    v1::PlannerKind kind = v1::PLANNER_KIND_UNSPECIFIED;
    PlannerKindFromName(options.planner, &kind);
    impl->base_config.set_planner(kind);
  }
  impl->base_config.set_seed(options.seed);
  for (const auto& [k, v] : options.labels) (*impl->base_config.mutable_labels())[k] = v;
  impl->connection.server = options.server;
  impl->connection.token = options.token;
  impl->connection.tls_ca = options.tls_ca;
  impl->connection.tls = !options.tls_ca.empty();
  auto channel = MakeChannel(impl->connection);
  if (!channel.ok()) return channel.status();
  impl->channel = *std::move(channel);
  impl->stub = v1::Ferret::NewStub(impl->channel);
  return std::unique_ptr<SearchBridge>(new SearchBridge(std::move(impl)));
}

SearchBridge::SearchBridge(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SearchBridge::~SearchBridge() { (void)Close(); }

absl::Status SearchBridge::Start(const SearchGoal& goal) {
  if (absl::Status s = Close(); !s.ok() && !absl::IsNotFound(s)) return s;
  v1::SessionConfig config = impl_->base_config;
  for (const std::string& image : goal.target_images) config.mutable_target()->add_images(image);
  if (!goal.target_class.empty()) config.mutable_target()->set_class_name(goal.target_class);
  RobotSessionOptions session;
  session.connection = impl_->connection;
  session.step_timeout_seconds = impl_->options.step_timeout_seconds;
  session.max_reconnects = impl_->options.max_reconnects;
  auto created = RobotSession::Create(impl_->stub.get(), config, session);
  if (!created.ok()) return created.status();
  impl_->session = *std::move(created);
  impl_->steps = 0;
  return absl::OkStatus();
}

absl::StatusOr<PlannedStep> SearchBridge::Step(const SensorCapture& capture) {
  if (!impl_->session) return absl::FailedPreconditionError("no search started");
  v1::PlanningBudget budget;
  budget.set_seconds(impl_->options.budget_seconds);
  budget.set_simulations(impl_->options.budget_simulations);
  auto reply = impl_->session->Step(ToObservation(capture), budget);
  if (!reply.ok()) return reply.status();
  ++impl_->steps;
  return ToPlannedStep(*reply, impl_->scene.workspace);
}

absl::StatusOr<BeliefView> SearchBridge::Belief(double min_probability) {
  if (!impl_->session) return absl::FailedPreconditionError("no search started");
  grpc::ClientContext context;
  Authorize(impl_->connection, &context);
  RouteTo(impl_->session->id(), &context);
  v1::GetBeliefRequest request;
  request.set_session_id(impl_->session->id());
  v1::Belief belief;
  if (grpc::Status s = impl_->stub->GetBelief(&context, request, &belief); !s.ok()) {
    return FromGrpc(s);
  }
  return ToBeliefView(belief, impl_->scene.workspace, 0, min_probability);
}

absl::Status SearchBridge::Close() {
  if (!impl_->session) return absl::OkStatus();
  const std::string id = impl_->session->id();
  impl_->session.reset();
  grpc::ClientContext context;
  Authorize(impl_->connection, &context);
  RouteTo(id, &context);
  v1::CloseSessionRequest request;
  request.set_session_id(id);
  v1::Session closed;
  return FromGrpc(impl_->stub->CloseSession(&context, request, &closed));
}

std::string SearchBridge::session_id() const {
  return impl_->session ? impl_->session->id() : std::string();
}
std::uint32_t SearchBridge::steps() const { return impl_->steps; }
Joints SearchBridge::initial_joints() const {
  const world::Workspace& w = impl_->scene.workspace;
  const auto& head = w.head_presets[static_cast<std::size_t>(w.initial.head)];
  return {head.pan, head.tilt, w.lift_levels[static_cast<std::size_t>(w.initial.lift)].height};
}

}  // namespace ferret::client::ros_bridge
