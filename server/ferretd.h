// Ferretd: the whole server built from ServerOptions: store, registry, planning pool, auth,
// the gRPC server with the health service and reflection. ferretd's main parses flags and
// calls Start / Drain; tests can run it in-process the same way.
#pragma once

#include <memory>

#include <grpcpp/server.h>

#include "absl/status/status.h"
#include "server/ferret_service.h"
#include "server/metrics/metrics_endpoint.h"
#include "server/server_options.h"
#include "server/store/session_store.h"

namespace ferret::server {

class Ferretd {
 public:
  explicit Ferretd(ServerOptions options);
  ~Ferretd();

  // Opens the store (UNAVAILABLE when it cannot), binds (UNAVAILABLE naming the address when
  // it cannot), serves health as NOT_SERVING while it restores every open session, then
  // SERVING. Returns once serving.
  absl::Status Start();
  // The bound port (useful with port 0).
  int port() const { return port_; }
  // SIGTERM: health NOT_SERVING, new steps refused with UNAVAILABLE, in-flight calls get up
  // to drain_seconds to finish (their steps are committed), then everything stops.
  void Drain();
  int restored_sessions() const { return restored_; }
  // The bound metrics port; 0 without ServerOptions::metrics_listen.
  int metrics_port() const { return metrics_endpoint_ ? metrics_endpoint_->port() : 0; }

 private:
  ServerOptions options_;
  std::unique_ptr<SessionStore> store_;
  std::unique_ptr<SessionRegistry> registry_;
  std::unique_ptr<PlanningPool> pool_;
  std::unique_ptr<PerceptionWorkers> perception_;
  std::unique_ptr<Authenticator> auth_;
  std::unique_ptr<LatencyRecorder> metrics_;
  std::unique_ptr<StepCounters> counters_;
  std::unique_ptr<Checkpointer> checkpointer_;  // after metrics_ and the sessions' store
  std::unique_ptr<CommitLead> commit_lead_;     // before the writers (their writes report to it)
  std::unique_ptr<StoreWriter> writer_;         // after them too (their writes use them)
  std::unique_ptr<StoreWriter> log_writer_;
  std::unique_ptr<StoreWriter> frame_writer_;
  std::unique_ptr<MemoryTrimmer> trimmer_;  // before the service (it tells it of closes)
  std::unique_ptr<FerretService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<MetricsEndpoint> metrics_endpoint_;  // reads everything above while it runs
  int port_ = 0;
  int restored_ = 0;
};

}  // namespace ferret::server
