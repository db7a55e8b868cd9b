#include "server/ferret_service.h"

#include <atomic>
#include <memory>

#include "absl/cleanup/cleanup.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "server/grpc_status.h"

namespace ferret::server {
namespace {

std::string Authorization(const grpc::ServerContext* ctx) {
  const auto& md = ctx->client_metadata();
  auto it = md.find("authorization");
  return it == md.end() ? std::string() : std::string(it->second.data(), it->second.size());
}

std::optional<std::chrono::system_clock::time_point> Deadline(const grpc::ServerContext* ctx) {
  const auto d = ctx->deadline();
  // gRPC reports "no deadline" as a time point centuries away.
  if (d > std::chrono::system_clock::now() + std::chrono::hours(24 * 365)) return std::nullopt;
  return d;
}

// True once the client of `ctx` has been gone for `grace` seconds (ServerOptions::
// gone_client_grace_seconds); may be polled from several threads.
std::function<bool()> GoneForGrace(grpc::ServerContext* ctx, double grace) {
  auto gone_at = std::make_shared<std::atomic<std::int64_t>>(0);  // steady ns; 0: not seen
  return [ctx, grace, gone_at] {
    if (!ctx->IsCancelled()) return false;
    const std::int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                 std::chrono::steady_clock::now().time_since_epoch())
                                 .count();
    std::int64_t first = 0;
    if (gone_at->compare_exchange_strong(first, now)) first = now;
    return static_cast<double>(now - first) * 1e-9 >= grace;
  };
}

void SetLatency(const LatencySummary& s, v1::LatencyStats* out) {
  out->set_count(s.count);
  out->set_errors(s.errors);
  out->set_p50_seconds(s.p50);
  out->set_p90_seconds(s.p90);
  out->set_p99_seconds(s.p99);
  out->set_max_seconds(s.max);
}

v1::StepError ToStepError(const absl::Status& s, std::uint64_t expected) {
  v1::StepError e;
  e.set_code(ToStepErrorCode(s));
  e.set_message(std::string(s.message()));
  if (s.code() == absl::StatusCode::kAborted) e.set_expected_sequence(expected);
  return e;
}

}  // namespace

FerretService::FerretService(SessionRegistry* registry, PlanningPool* pool,
                             Checkpointer* checkpointer, const Authenticator* auth,
                             LatencyRecorder* metrics, ServiceOptions options)
    : registry_(registry),
      pool_(pool),
      checkpointer_(checkpointer),
      auth_(auth),
      metrics_(metrics),
      options_(std::move(options)) {}

void FerretService::StartDraining() {
  {
    absl::MutexLock lock(&steps_mu_);
    draining_.store(true);
  }
  for (const auto& s : registry_->All()) s->WakeWatchers();
  // Streams waiting for the robot's next message end now; those in a step end after it.
  absl::MutexLock lock(&streams_mu_);
  for (const auto& [ctx, stepping] : streams_) {
    if (!stepping) ctx->TryCancel();
  }
}

bool FerretService::WaitForSteps(std::chrono::system_clock::time_point deadline) {
  absl::MutexLock lock(&steps_mu_);
  return steps_mu_.AwaitWithDeadline(
      absl::Condition(
          +[](int* running) { return *running == 0; }, &steps_running_),
      absl::FromChrono(deadline));
}

bool FerretService::SetStreamStepping(grpc::ServerContext* ctx, bool stepping) {
  absl::MutexLock lock(&streams_mu_);
  streams_[ctx] = stepping;
  return !draining_.load();
}

absl::StatusOr<Principal> FerretService::Authenticate(const char* method,
                                                      grpc::ServerContext* ctx) const {
  absl::StatusOr<Principal> who = auth_->Authenticate(Authorization(ctx));
  std::uint64_t unlogged = 0;
  if (!who.ok() && auth_->ShouldLogFailure(&unlogged)) {
    // The peer and the reason, never what was presented.
    spdlog::warn(
        "{} from {}: authentication failed: {} ({} more failures unlogged since the "
        "last one)",
        method, ctx->peer(), std::string(who.status().message()), unlogged);
  }
  return who;
}

grpc::Status FerretService::Handle(const char* method, grpc::ServerContext* ctx,
                                   const std::function<absl::Status(const Principal&)>& body) {
  const auto start = std::chrono::steady_clock::now();
  absl::Status status;
  if (!ready_.load()) {
    status = absl::UnavailableError("the server is restoring sessions; retry shortly");
  } else if (draining_.load()) {
    status = absl::UnavailableError("the server is shutting down; retry on another replica");
  } else {
    absl::StatusOr<Principal> who = Authenticate(method, ctx);
    status = who.ok() ? body(*who) : who.status();
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  metrics_->RecordCall(method, seconds, status.code());
  if (status.code() == absl::StatusCode::kInternal) {
    spdlog::error("{}: {}", method, std::string(status.message()));
  }
  return ToGrpcStatus(status);
}

grpc::Status FerretService::CreateSession(grpc::ServerContext* ctx,
                                          const v1::CreateSessionRequest* request,
                                          v1::Session* response) {
  return Handle("CreateSession", ctx, [&](const Principal& who) {
    auto s = registry_->Create(who, *request);
    if (!s.ok()) return s.status();
    *response = (*s)->Describe();
    spdlog::info("session {} created by '{}' ({} planner)", response->id(), who.name,
                 v1::PlannerKind_Name(response->config().planner()));
    return absl::OkStatus();
  });
}

grpc::Status FerretService::GetSession(grpc::ServerContext* ctx,
                                       const v1::GetSessionRequest* request,
                                       v1::Session* response) {
  return Handle("GetSession", ctx, [&](const Principal& who) {
    auto s = registry_->Find(who, request->session_id());
    if (!s.ok()) return s.status();
    *response = (*s)->Describe();
    return absl::OkStatus();
  });
}

grpc::Status FerretService::ListSessions(grpc::ServerContext* ctx,
                                         const v1::ListSessionsRequest* request,
                                         v1::ListSessionsResponse* response) {
  return Handle("ListSessions", ctx, [&](const Principal& who) {
    auto list = registry_->List(who, *request);
    if (!list.ok()) return list.status();
    *response = *std::move(list);
    return absl::OkStatus();
  });
}

grpc::Status FerretService::CloseSession(grpc::ServerContext* ctx,
                                         const v1::CloseSessionRequest* request,
                                         v1::Session* response) {
  return Handle("CloseSession", ctx, [&](const Principal& who) {
    auto s = registry_->Find(who, request->session_id());
    if (!s.ok()) return s.status();
    auto closed = (*s)->Close();
    if (!closed.ok()) return closed.status();
    registry_->Closed((*s)->id());
    if (options_.trimmer != nullptr) options_.trimmer->SessionClosed();
    *response = *std::move(closed);
    return absl::OkStatus();
  });
}

absl::StatusOr<v1::StepReply> FerretService::RunStep(grpc::ServerContext* ctx,
                                                     const std::shared_ptr<ServerSession>& session,
                                                     const v1::ObservationMessage& message) {
  StepContext step;
  step.pool = pool_;
  step.perception = options_.perception;
  step.metrics = metrics_;
  step.deadline = Deadline(ctx);
  step.deadline_margin = options_.deadline_margin;
  step.client_gone = GoneForGrace(ctx, options_.gone_client_grace_seconds);
  // The drain's end cut the call (no resend can come to this server), or another replica took
  // the session over (this copy's answer can never be stored).
  step.cut = [ctx, session, registry = registry_, draining = &draining_] {
    return (draining->load() && ctx->IsCancelled()) || !registry->Serves(session->id());
  };
  step.observation_limits = options_.observation_limits;
  step.input_limits = options_.input_limits;
  step.observation_limits.max_objects = options_.input_limits.max_observation_objects;
  step.cloud_limits.max_points = options_.input_limits.max_cloud_points;
  step.image_limits.max_width = options_.input_limits.max_image_side;
  step.image_limits.max_height = options_.input_limits.max_image_side;
  step.redo_limit_seconds = options_.redo_limit_seconds;
  step.writer = options_.writer;
  step.log_writer = options_.log_writer;
  step.frame_writer = options_.frame_writer;
  step.commit_lead_seconds = options_.commit_lead_seconds;
  step.commit_lead = options_.commit_lead;
  {
    // Counted under the lock StartDraining sets the flag under: a drain waits for every step
    // that began, and none begins after it.
    absl::MutexLock lock(&steps_mu_);
    if (draining_.load()) {
      return absl::UnavailableError("the server is shutting down; reconnect and resend");
    }
    ++steps_running_;
  }
  const absl::Cleanup done = [this] {
    absl::MutexLock lock(&steps_mu_);
    --steps_running_;
  };
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<v1::StepReply> reply =
      session->Step(message.sequence(), message.observation(), message.budget(), step);
  if (options_.trimmer != nullptr) options_.trimmer->StepEnded();
  if (reply.ok() && reply->replayed() && options_.counters != nullptr) {
    options_.counters->Add(options_.counters->replayed_steps, 1);
  }
  if (reply.ok() && !reply->replayed()) {
    // What the server adds inside the call: validation, conversion, the store, the reply.
    const v1::PlanStats& st = reply->stats();
    if (StepCounters* c = options_.counters; c != nullptr) {
      c->Add(c->steps, 1);
      c->Add(c->simulations_fresh, st.simulations_fresh());
      c->Add(c->simulations_replayed, st.simulations_replayed());
    }
    metrics_->Record(
        "step_overhead",
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() -
            st.queue_seconds() - st.perception_queue_seconds() - st.perception_seconds() -
            st.belief_update_seconds() - st.replay_seconds() - st.planning_seconds());
  }
  return reply;
}

grpc::Status FerretService::Step(grpc::ServerContext* ctx, const v1::StepRequest* request,
                                 v1::StepReply* response) {
  std::uint64_t expected = 0;
  grpc::Status status = Handle("Step", ctx, [&](const Principal& who) {
    auto s = registry_->Find(who, request->session_id());
    if (!s.ok()) return s.status();
    v1::ObservationMessage message;
    message.set_sequence(request->sequence());
    *message.mutable_observation() = request->observation();
    *message.mutable_budget() = request->budget();
    auto reply = RunStep(ctx, *s, message);
    checkpointer_->Schedule(*s);
    if (!reply.ok()) {
      expected = (*s)->next_sequence();
      return reply.status();
    }
    *response = *std::move(reply);
    return absl::OkStatus();
  });
  if (status.error_code() == grpc::StatusCode::ABORTED) {
    // The expected sequence travels in the status details as a serialized StepError.
    absl::Status aborted = absl::AbortedError(status.error_message());
    return {status.error_code(), status.error_message(),
            ToStepError(aborted, expected).SerializeAsString()};
  }
  return status;
}

grpc::Status FerretService::EndConnect(std::chrono::steady_clock::time_point start,
                                       const absl::Status& ended) {
  metrics_->RecordCall(
      "Connect", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
      ended.code());
  return ToGrpcStatus(ended);
}

grpc::Status FerretService::Connect(
    grpc::ServerContext* ctx,
    grpc::ServerReaderWriter<v1::ServerMessage, v1::RobotMessage>* stream) {
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<Principal> who = Authenticate("Connect", ctx);
  if (!who.ok()) return ToGrpcStatus(who.status());
  if (!ready_.load() || draining_.load()) {
    return ToGrpcStatus(absl::UnavailableError("the server is not serving; retry shortly"));
  }
  // Registered so that a drain can end the stream while it waits for the robot.
  const absl::Cleanup forget = [this, ctx] {
    absl::MutexLock lock(&streams_mu_);
    streams_.erase(ctx);
  };
  std::shared_ptr<ServerSession> session;
  v1::RobotMessage in;
  while (SetStreamStepping(ctx, false) && stream->Read(&in)) {
    if (!SetStreamStepping(ctx, true)) break;
    v1::ServerMessage out;
    if (in.has_attach()) {
      auto s = registry_->Find(*who, in.attach().session_id());
      if (!s.ok()) {
        // Attaching to what does not exist cannot be fixed on this stream.
        return ToGrpcStatus(s.status());
      }
      session = *s;
      *out.mutable_attached()->mutable_session() = session->Describe();
    } else if (in.has_observation()) {
      const auto step_start = std::chrono::steady_clock::now();
      v1::StepReply* reply = out.mutable_step();
      // A session another replica took over is served there: this stream ends, so that the
      // robot reconnects (through the proxy, to where its calls go now) and resends.
      const auto moved = [&] {
        return EndConnect(start, absl::UnavailableError(fmt::format(
                                     "session {} is served by another replica now; reconnect "
                                     "and resend",
                                     session->id())));
      };
      if (session && !registry_->Serves(session->id())) return moved();
      absl::StatusOr<v1::StepReply> r =
          session ? RunStep(ctx, session, in.observation())
                  : absl::FailedPreconditionError("attach to a session before observing");
      if (!r.ok() && session && !registry_->Serves(session->id())) {
        return moved();  // lost while stepping: nothing was stored
      }
      if (draining_.load() && !r.ok()) {
        r = absl::UnavailableError("the server is shutting down; reconnect and resend");
      }
      if (r.ok()) {
        *reply = *std::move(r);
      } else {
        reply->set_sequence(in.observation().sequence());
        if (session) reply->set_session_id(session->id());
        *reply->mutable_error() = ToStepError(r.status(), session ? session->next_sequence() : 0);
      }
      metrics_->RecordCall(
          "Connect.step",
          std::chrono::duration<double>(std::chrono::steady_clock::now() - step_start).count(),
          reply->has_error() ? static_cast<absl::StatusCode>(reply->error().code())
                             : absl::StatusCode::kOk);
    } else {
      v1::StepReply* reply = out.mutable_step();
      *reply->mutable_error() = ToStepError(absl::InvalidArgumentError("empty RobotMessage"), 0);
    }
    const bool written = stream->Write(out);
    // The deferred snapshot once the answer is on its way (it would compete for a core).
    if (in.has_observation() && session) checkpointer_->Schedule(session);
    if (!written) break;
  }
  return EndConnect(
      start, draining_.load()
                 ? absl::UnavailableError("the server is shutting down; reconnect and resend")
                 : absl::OkStatus());
}

grpc::Status FerretService::GetBelief(grpc::ServerContext* ctx, const v1::GetBeliefRequest* request,
                                      v1::Belief* response) {
  return Handle("GetBelief", ctx, [&](const Principal& who) {
    auto s = registry_->Find(who, request->session_id());
    if (!s.ok()) return s.status();
    if (request->png_scale() > 16) {
      return absl::InvalidArgumentError(
          fmt::format("png_scale = {}, at most 16", request->png_scale()));
    }
    auto b = (*s)->Belief(request->include_png(), request->include_log_odds(),
                          static_cast<int>(std::max(1u, request->png_scale())));
    if (!b.ok()) return b.status();
    *response = *std::move(b);
    return absl::OkStatus();
  });
}

grpc::Status FerretService::WatchSession(grpc::ServerContext* ctx,
                                         const v1::WatchSessionRequest* request,
                                         grpc::ServerWriter<v1::SessionEvent>* writer) {
  std::shared_ptr<ServerSession> session;
  std::string watcher;
  grpc::Status status = Handle("WatchSession", ctx, [&](const Principal& who) {
    auto s = registry_->Find(who, request->session_id());
    if (!s.ok()) return s.status();
    absl::MutexLock lock(&streams_mu_);
    int& open = watches_[who.name];
    if (open >= options_.max_watches_per_principal) {
      return absl::ResourceExhaustedError(
          fmt::format("limit max_watches_per_principal = {}: '{}' has {} WatchSession streams open",
                      options_.max_watches_per_principal, who.name, open));
    }
    ++open;
    watcher = who.name;
    session = *s;
    return absl::OkStatus();
  });
  if (!status.ok()) return status;
  const absl::Cleanup unwatch = [this, &watcher] {
    absl::MutexLock lock(&streams_mu_);
    if (--watches_[watcher] == 0) watches_.erase(watcher);
  };
  // Events after `seen` follow the snapshot; one that lands in between is sent twice at most.
  std::uint64_t seen = session->WaitEvents(0, std::chrono::milliseconds(0), nullptr);
  v1::SessionEvent first = session->SnapshotEvent();
  auto ended = [](const v1::Session& s) {
    return s.state() == v1::SESSION_STATE_DONE || s.state() == v1::SESSION_STATE_CLOSED ||
           s.state() == v1::SESSION_STATE_FAILED;
  };
  if (!writer->Write(first) || ended(first.session())) return grpc::Status::OK;
  while (!ctx->IsCancelled() && !draining_.load()) {
    std::vector<v1::SessionEvent> events;
    seen = session->WaitEvents(seen, std::chrono::milliseconds(200), &events);
    for (const v1::SessionEvent& e : events) {
      if (!writer->Write(e)) return grpc::Status::OK;
      if (ended(e.session())) return grpc::Status::OK;
    }
  }
  return grpc::Status::OK;
}

grpc::Status FerretService::PauseSession(grpc::ServerContext* ctx,
                                         const v1::PauseSessionRequest* request,
                                         v1::Session* response) {
  return Handle("PauseSession", ctx, [&](const Principal& who) {
    auto s = registry_->Find(who, request->session_id());
    if (!s.ok()) return s.status();
    auto r = (*s)->Pause();
    if (!r.ok()) return r.status();
    *response = *std::move(r);
    return absl::OkStatus();
  });
}

grpc::Status FerretService::ResumeSession(grpc::ServerContext* ctx,
                                          const v1::ResumeSessionRequest* request,
                                          v1::Session* response) {
  return Handle("ResumeSession", ctx, [&](const Principal& who) {
    auto s = registry_->Find(who, request->session_id());
    if (!s.ok()) return s.status();
    auto r = (*s)->Resume();
    if (!r.ok()) return r.status();
    *response = *std::move(r);
    return absl::OkStatus();
  });
}

grpc::Status FerretService::OverrideNextAction(grpc::ServerContext* ctx,
                                               const v1::OverrideNextActionRequest* request,
                                               v1::Session* response) {
  return Handle("OverrideNextAction", ctx, [&](const Principal& who) {
    auto s = registry_->Find(who, request->session_id());
    if (!s.ok()) return s.status();
    auto r = (*s)->Override(request->action());
    if (!r.ok()) return r.status();
    *response = *std::move(r);
    return absl::OkStatus();
  });
}

grpc::Status FerretService::GetServerStats(grpc::ServerContext* ctx,
                                           const v1::GetServerStatsRequest* /*request*/,
                                           v1::ServerStats* response) {
  return Handle("GetServerStats", ctx, [&](const Principal& who) {
    response->set_version(options_.version);
    response->set_uptime_seconds(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count());
    // A robot counts its own sessions only; an operator every one.
    response->set_open_sessions(static_cast<std::uint32_t>(registry_->open_sessions(&who)));
    response->set_planning_workers(static_cast<std::uint32_t>(pool_->workers()));
    response->set_planning_in_flight(static_cast<std::uint32_t>(pool_->in_flight()));
    response->set_planning_queued(static_cast<std::uint32_t>(pool_->queued()));
    for (const auto& [name, summary] : metrics_->All()) {
      if (name == "planning") {
        SetLatency(summary, response->mutable_planning());
      } else if (name == "queue_wait") {
        SetLatency(summary, response->mutable_queue_wait());
      } else if (name == "perception") {
        SetLatency(summary, response->mutable_perception());
      } else {
        SetLatency(summary, &(*response->mutable_rpc())[name]);
      }
    }
    response->set_resident_bytes(ResidentBytes());
    return absl::OkStatus();
  });
}

}  // namespace ferret::server
