#include "server/ferretd.h"

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/resource_quota.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/server_builder.h>
#include <spdlog/spdlog.h>

#include "server/store/open_store.h"
#include "server/work/malloc_tuning.h"

namespace ferret::server {
namespace {

// After the steps: how long other calls (a belief PNG, a listing) may take to finish.
constexpr std::chrono::milliseconds kCloseGrace{500};

absl::StatusOr<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::InvalidArgumentError(fmt::format("cannot read '{}'", path));
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

Ferretd::Ferretd(ServerOptions options) : options_(std::move(options)) {}

Ferretd::~Ferretd() {
  if (server_) Drain();
}

absl::Status Ferretd::Start() {
  if (absl::Status s = options_.Validate(); !s.ok()) return s;
  const auto started = std::chrono::system_clock::now();
  auto store = OpenSessionStore(options_.store, {options_.replica_id, options_.lease_seconds});
  if (!store.ok()) return store.status();
  store_ = *std::move(store);
  if (absl::Status s = CheckSemanticModel(options_.semantic); !s.ok()) return s;
  PerceptionSetup perception;
  perception.semantic = options_.semantic;
  registry_ = std::make_unique<SessionRegistry>(store_.get(), options_.limits, perception);
  const int workers = options_.workers > 0
                          ? options_.workers
                          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  ConfigureMalloc(workers);
  pool_ =
      std::make_unique<PlanningPool>(workers, options_.max_queued_steps, options_.planning_nice);
  perception_ = std::make_unique<PerceptionWorkers>(
      options_.perception_threads > 0 ? options_.perception_threads : workers);
  metrics_ = std::make_unique<LatencyRecorder>();
  if (options_.commit_lead_seconds > 0.0) {
    CommitLeadOptions lead;
    lead.floor_seconds = options_.commit_lead_seconds;
    commit_lead_ = std::make_unique<CommitLead>(lead);
  }
  writer_ = std::make_unique<StoreWriter>();
  // Complete step rows, 20 ms after the reply (during the next step's search when a robot
  // steps back to back). At normal priority (store_writer.h): below the planning threads, a
  // completion held the store for up to 70 ms with 8 sensor sessions on 2 cores.
  log_writer_ = std::make_unique<StoreWriter>(std::chrono::milliseconds(20));
  frame_writer_ = std::make_unique<StoreWriter>();
  // 50 ms after a step: a robot executing its action is idle by then, a benchmark's next
  // step is already queued (and the checkpoint usually waits for a later one).
  checkpointer_ = std::make_unique<Checkpointer>(
      metrics_.get(), [store = store_.get()] { store->Maintain(); }, std::chrono::milliseconds(50));
  auth_ = std::make_unique<Authenticator>(options_.tokens);
  ServiceOptions so;
  so.deadline_margin = options_.deadline_margin;
  so.redo_limit_seconds = options_.redo_limit_seconds;
  so.input_limits = options_.limits.input;
  so.writer = writer_.get();
  so.log_writer = log_writer_.get();
  so.frame_writer = frame_writer_.get();
  so.commit_lead_seconds = options_.commit_lead_seconds;
  so.gone_client_grace_seconds = options_.gone_client_grace_seconds;
  so.max_watches_per_principal = options_.max_watches_per_principal;
  so.commit_lead = commit_lead_.get();
  so.perception = perception_.get();
  trimmer_ = std::make_unique<MemoryTrimmer>(
      std::chrono::milliseconds(1000),
      [registry = registry_.get()] { return registry->open_sessions(); });
  so.trimmer = trimmer_.get();
  counters_ = std::make_unique<StepCounters>();
  so.counters = counters_.get();
  service_ = std::make_unique<FerretService>(registry_.get(), pool_.get(), checkpointer_.get(),
                                             auth_.get(), metrics_.get(), so);

  std::shared_ptr<grpc::ServerCredentials> credentials;
  if (options_.tls_cert.empty()) {
    credentials = grpc::InsecureServerCredentials();
  } else {
    auto cert = ReadFile(options_.tls_cert);
    auto key = ReadFile(options_.tls_key);
    if (!cert.ok()) return cert.status();
    if (!key.ok()) return key.status();
    grpc::SslServerCredentialsOptions ssl;
    ssl.pem_key_cert_pairs.push_back({*key, *cert});
    if (!options_.tls_client_ca.empty()) {
      auto ca = ReadFile(options_.tls_client_ca);
      if (!ca.ok()) return ca.status();
      ssl.pem_root_certs = *ca;
      ssl.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
    }
    credentials = grpc::SslServerCredentials(ssl);
  }

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options_.listen, credentials, &port_);
  builder.RegisterService(service_.get());
  builder.SetMaxReceiveMessageSize(options_.max_message_bytes);
  builder.SetMaxSendMessageSize(options_.max_message_bytes);
  // Every sync call holds a thread while it runs (streams for their whole life): bounded, so
  // that a flood of streams is refused by gRPC instead of exhausting the process.
  grpc::ResourceQuota quota("ferretd");
  quota.SetMaxThreads(options_.max_rpc_threads);
  builder.SetResourceQuota(quota);
  // Keepalive (documented in the README for clients): the server pings idle connections every
  // 60 s and accepts client pings every 10 s or more, also without calls in flight.
  // gRPC sets SO_REUSEPORT by default, so a second ferretd on the same port would share it
  // silently; a taken port must be an error.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 60'000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 20'000);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10'000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  server_ = builder.BuildAndStart();
  if (!server_ || port_ == 0) {
    server_.reset();
    return absl::UnavailableError(
        fmt::format("cannot listen on '{}' (address in use, or not an address of this machine)",
                    options_.listen));
  }
  grpc::HealthCheckServiceInterface* health = server_->GetHealthCheckService();
  health->SetServingStatus(false);
  const auto restore_start = std::chrono::steady_clock::now();
  auto restored = registry_->RestoreAll();
  if (!restored.ok()) return restored.status();
  restored_ = *restored;
  if (!options_.metrics_listen.empty()) {
    MetricsSources sources;
    sources.latencies = metrics_.get();
    sources.counters = counters_.get();
    sources.registry = registry_.get();
    sources.pool = pool_.get();
    sources.store_path = IsPostgresStore(options_.store) ? "" : options_.store;
    sources.version = so.version;
    sources.started = started;
    sources.restore_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - restore_start).count();
    sources.restored_sessions = restored_;
    auto endpoint = MetricsEndpoint::Start(options_.metrics_listen, sources, auth_.get());
    if (!endpoint.ok()) return endpoint.status();
    metrics_endpoint_ = *std::move(endpoint);
  }
  // Sessions restored by re-executing steps get their snapshot soon.
  for (const auto& session : registry_->All()) checkpointer_->Schedule(session);
  service_->SetReady(true);
  health->SetServingStatus(true);
  return absl::OkStatus();
}

void Ferretd::Drain() {
  if (!server_) return;
  // NOT_SERVING for good: later status updates are ignored.
  server_->GetHealthCheckService()->Shutdown();
  service_->StartDraining();
  const auto deadline = std::chrono::system_clock::now() +
                        std::chrono::milliseconds(static_cast<int>(options_.drain_seconds * 1000));
  // Steps in flight finish (their answers are committed and sent), then the transport gets a
  // short grace: gRPC's Shutdown otherwise waits for the connections of robots that are idle
  // between steps (measured: 5 s for one idle client channel, 2 ms when the client polls it).
  if (!service_->WaitForSteps(deadline)) {
    spdlog::warn("drain: steps still running after {} s are cancelled", options_.drain_seconds);
  }
  server_->Shutdown(std::min(deadline, std::chrono::system_clock::now() + kCloseGrace));
  server_->Wait();
  pool_->Shutdown();
  // The last steps' complete rows, then their deferred snapshots, so that a restart has
  // nothing to re-execute.
  frame_writer_->Flush();  // before the records that refer to the frames
  writer_->Flush();
  log_writer_->Flush();
  checkpointer_->Flush();
  server_.reset();
}

}  // namespace ferret::server
