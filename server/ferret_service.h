// FerretService: the ferret.v1.Ferret gRPC service (synchronous API: gRPC's thread pool runs
// the handlers; planning itself runs on the shared PlanningPool). One short handler per RPC:
// authenticate, validate and convert, call the registry or the session, convert back; errors
// leave through ToGrpcStatus (grpc_status.h) only.
//
// Thread-safety: every handler may run concurrently; state lives in the registry, the pool
// and the sessions, each guarded on its own (no lock is held around planning).
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "ferret/v1/service.grpc.pb.h"
#include "server/auth/authenticator.h"
#include "server/metrics/latency_recorder.h"
#include "server/metrics/step_counters.h"
#include "server/session/session_registry.h"
#include "server/work/checkpointer.h"
#include "server/work/commit_lead.h"
#include "server/work/memory_trimmer.h"
#include "server/work/perception_workers.h"
#include "server/work/planning_pool.h"
#include "server/work/store_writer.h"

namespace ferret::server {

struct ServiceOptions {
  double deadline_margin = 0.05;  // seconds kept free before a call's deadline
  ObservationLimits observation_limits;
  // The step's (budget, objects, cloud points, image size); observation_limits' max_objects
  // and the cloud and image limits follow it.
  InputLimits input_limits;
  double redo_limit_seconds = 2.0;          // StepContext::redo_limit_seconds
  StoreWriter* writer = nullptr;            // StepContext::writer (borrowed, outlives the service)
  StoreWriter* log_writer = nullptr;        // StepContext::log_writer (likewise)
  StoreWriter* frame_writer = nullptr;      // StepContext::frame_writer (likewise)
  double commit_lead_seconds = 0.005;       // StepContext::commit_lead_seconds
  double gone_client_grace_seconds = 2.0;   // ServerOptions::gone_client_grace_seconds
  int max_watches_per_principal = 32;       // ServerOptions::max_watches_per_principal
  CommitLead* commit_lead = nullptr;        // StepContext::commit_lead (borrowed)
  PerceptionWorkers* perception = nullptr;  // StepContext::perception (borrowed)
  MemoryTrimmer* trimmer = nullptr;         // told when a session closes (borrowed, optional)
  StepCounters* counters = nullptr;         // each step's counts added (borrowed, optional)
  std::string version = "0.1.0";
};

class FerretService final : public v1::Ferret::Service {
 public:
  // Everything is borrowed and must outlive the service. Sessions are handed to `checkpointer`
  // after each step (their deferred snapshots).
  FerretService(SessionRegistry* registry, PlanningPool* pool, Checkpointer* checkpointer,
                const Authenticator* auth, LatencyRecorder* metrics, ServiceOptions options);

  // While not ready (restoring) or draining, every RPC fails with UNAVAILABLE.
  void SetReady(bool ready) { ready_.store(ready); }
  void StartDraining();
  // Waits until no step is running (on any stream or call), or until `deadline`; true when
  // none is.
  bool WaitForSteps(std::chrono::system_clock::time_point deadline);

  grpc::Status CreateSession(grpc::ServerContext* ctx, const v1::CreateSessionRequest* request,
                             v1::Session* response) override;
  grpc::Status GetSession(grpc::ServerContext* ctx, const v1::GetSessionRequest* request,
                          v1::Session* response) override;
  grpc::Status ListSessions(grpc::ServerContext* ctx, const v1::ListSessionsRequest* request,
                            v1::ListSessionsResponse* response) override;
  grpc::Status CloseSession(grpc::ServerContext* ctx, const v1::CloseSessionRequest* request,
                            v1::Session* response) override;
  grpc::Status Connect(
      grpc::ServerContext* ctx,
      grpc::ServerReaderWriter<v1::ServerMessage, v1::RobotMessage>* stream) override;
  grpc::Status Step(grpc::ServerContext* ctx, const v1::StepRequest* request,
                    v1::StepReply* response) override;
  grpc::Status GetBelief(grpc::ServerContext* ctx, const v1::GetBeliefRequest* request,
                         v1::Belief* response) override;
  grpc::Status WatchSession(grpc::ServerContext* ctx, const v1::WatchSessionRequest* request,
                            grpc::ServerWriter<v1::SessionEvent>* writer) override;
  grpc::Status PauseSession(grpc::ServerContext* ctx, const v1::PauseSessionRequest* request,
                            v1::Session* response) override;
  grpc::Status ResumeSession(grpc::ServerContext* ctx, const v1::ResumeSessionRequest* request,
                             v1::Session* response) override;
  grpc::Status OverrideNextAction(grpc::ServerContext* ctx,
                                  const v1::OverrideNextActionRequest* request,
                                  v1::Session* response) override;
  grpc::Status GetServerStats(grpc::ServerContext* ctx, const v1::GetServerStatsRequest* request,
                              v1::ServerStats* response) override;

 private:
  // The caller of `method`; a failure is logged with the peer's address (rate-limited,
  // Authenticator::ShouldLogFailure), never with the token.
  absl::StatusOr<Principal> Authenticate(const char* method, grpc::ServerContext* ctx) const;
  // Availability, authentication, latency accounting and the status conversion around `body`.
  grpc::Status Handle(const char* method, grpc::ServerContext* ctx,
                      const std::function<absl::Status(const Principal&)>& body);
  // Records whether the Connect stream of `ctx` is in a step; false once draining.
  bool SetStreamStepping(grpc::ServerContext* ctx, bool stepping);
  absl::StatusOr<v1::StepReply> RunStep(grpc::ServerContext* ctx,
                                        const std::shared_ptr<ServerSession>& session,
                                        const v1::ObservationMessage& message);
  // Ends a Connect stream begun at `start` with `ended` (recorded with its latency); e.g.
  // UNAVAILABLE when another replica took its session over: the robot reconnects and resends.
  grpc::Status EndConnect(std::chrono::steady_clock::time_point start, const absl::Status& ended);

  SessionRegistry* const registry_;
  PlanningPool* const pool_;
  Checkpointer* const checkpointer_;
  const Authenticator* const auth_;
  LatencyRecorder* const metrics_;
  const ServiceOptions options_;
  const std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  std::atomic<bool> ready_{false};
  std::atomic<bool> draining_{false};
  absl::Mutex streams_mu_;
  // Open Connect streams: in a step?
  std::map<grpc::ServerContext*, bool> streams_ ABSL_GUARDED_BY(streams_mu_);
  // Open WatchSession streams by principal (max_watches_per_principal).
  std::map<std::string, int> watches_ ABSL_GUARDED_BY(streams_mu_);
  absl::Mutex steps_mu_;
  int steps_running_ ABSL_GUARDED_BY(steps_mu_) = 0;
};

}  // namespace ferret::server
