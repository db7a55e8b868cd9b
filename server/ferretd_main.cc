// ferretd: the ferret planning server. Parses flags (over an optional YAML config), configures
// logging, starts the server and waits for SIGTERM/SIGINT, then drains and exits.
#include <csignal>
#include <cstdio>
#include <fstream>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "server/ferretd.h"
#include "server/store/open_store.h"

int main(int argc, char** argv) {
  using ferret::server::ServerOptions;
  // Signals are taken by sigwait below; block them before any thread starts.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  CLI::App app{"ferretd: the ferret planning server (robot object search, GPOMCP)"};
  std::string config_file, token_file, port_file;
  ServerOptions flags;
  app.add_option("--config", config_file, "YAML config file; flags override it");
  auto* listen = app.add_option("--listen", flags.listen, "HOST:PORT (port 0: any free port)");
  auto* store =
      app.add_option("--store", flags.store,
                     "SQLite store file, or a PostgreSQL URI (postgresql://user@host:port/db)");
  auto* replica = app.add_option("--replica-id", flags.replica_id,
                                 "run as one of several replicas sharing a PostgreSQL store "
                                 "(an id unique among them)");
  auto* lease = app.add_option("--lease-seconds", flags.lease_seconds,
                               "replicas: how long a paused replica keeps its sessions");
  auto* workers = app.add_option("--workers", flags.workers, "planning workers (0: one per core)");
  auto* perception_threads =
      app.add_option("--perception-threads", flags.perception_threads,
                     "threads perceiving sensor frames, frames beyond wait their turn (0: one per "
                     "planning worker)");
  auto* max_sessions =
      app.add_option("--max-sessions", flags.limits.max_sessions, "open sessions at most");
  auto* max_queued =
      app.add_option("--max-queued-steps", flags.max_queued_steps, "steps waiting at most");
  auto* planning_nice =
      app.add_option(
             "--planning-nice", flags.planning_nice,
             "nice value of the planning workers, below the threads that answer robots (0: plan at "
             "normal priority, on the step's thread when a slot is free)")
          ->capture_default_str();
  auto* max_message =
      app.add_option("--max-message-bytes", flags.max_message_bytes, "largest request accepted");
  auto* cert = app.add_option("--tls-cert", flags.tls_cert, "server certificate (PEM)");
  auto* key = app.add_option("--tls-key", flags.tls_key, "server private key (PEM)");
  auto* ca = app.add_option("--tls-client-ca", flags.tls_client_ca,
                            "CA for client certificates (turns on mutual TLS)");
  app.add_option("--token-file", token_file,
                 "bearer tokens, one 'robot|operator NAME TOKEN' per line (turns on auth)");
  auto* insecure = app.add_flag("--allow-insecure-remote", flags.allow_insecure_remote,
                                "listen beyond loopback without TLS or tokens");
  auto* level = app.add_option("--log-level", flags.log_level, "trace|debug|info|warn|error");
  auto* json = app.add_flag("--log-json", flags.log_json, "log one JSON object per line");
  auto* drain = app.add_option("--drain-seconds", flags.drain_seconds,
                               "on SIGTERM, how long in-flight calls may finish");
  auto* redo = app.add_option("--redo-limit-seconds", flags.redo_limit_seconds,
                              "planning seconds a restart may re-execute per session (steps "
                              "are snapshotted in the background until then; 0: every step "
                              "before its reply)");
  auto* restore_limit =
      app.add_option("--restore-limit-seconds", flags.limits.restore_limit_seconds,
                     "at start, seconds one session's re-executed steps may take; beyond, it "
                     "is failed (0: no limit)");
  auto* lead = app.add_option("--commit-lead-seconds", flags.commit_lead_seconds,
                              "store a step's redo record at least this long before its "
                              "planning deadline, while the search finishes; longer when the "
                              "store is slow (0: after the search)");
  std::string semantic_classes;
  auto* semantic_model =
      app.add_option("--semantic-model", flags.semantic.model_path,
                     "YOLOv5 ONNX model for sensor frames whose target names a class");
  app.add_option("--semantic-classes", semantic_classes,
                 "its class names, one per line in class order (coco.names)");
  app.add_option("--port-file", port_file, "write the bound port to this file once serving");
  auto* metrics_listen =
      app.add_option("--metrics-listen", flags.metrics_listen,
                     "serve Prometheus metrics at http://HOST:PORT/metrics (port 0: any free "
                     "port; off by default)");
  std::string metrics_port_file;
  app.add_option("--metrics-port-file", metrics_port_file,
                 "write the bound metrics port to this file once serving");
  CLI11_PARSE(app, argc, argv);

  ServerOptions options;
  if (!config_file.empty()) {
    auto loaded = ferret::server::LoadServerConfig(config_file);
    if (!loaded.ok()) {
      std::fprintf(stderr, "ferretd: %s\n", std::string(loaded.status().message()).c_str());
      return 2;
    }
    options = *std::move(loaded);
  }
  if (*listen) options.listen = flags.listen;
  if (*store) options.store = flags.store;
  if (*replica) options.replica_id = flags.replica_id;
  if (*lease) options.lease_seconds = flags.lease_seconds;
  if (*metrics_listen) options.metrics_listen = flags.metrics_listen;
  if (*workers) options.workers = flags.workers;
  if (*perception_threads) options.perception_threads = flags.perception_threads;
  if (*max_sessions) options.limits.max_sessions = flags.limits.max_sessions;
  if (*max_queued) options.max_queued_steps = flags.max_queued_steps;
  if (*planning_nice) options.planning_nice = flags.planning_nice;
  if (*max_message) options.max_message_bytes = flags.max_message_bytes;
  if (*cert) options.tls_cert = flags.tls_cert;
  if (*key) options.tls_key = flags.tls_key;
  if (*ca) options.tls_client_ca = flags.tls_client_ca;
  if (*insecure) options.allow_insecure_remote = true;
  if (*level) options.log_level = flags.log_level;
  if (*json) options.log_json = true;
  if (*drain) options.drain_seconds = flags.drain_seconds;
  if (*redo) options.redo_limit_seconds = flags.redo_limit_seconds;
  if (*restore_limit) options.limits.restore_limit_seconds = flags.limits.restore_limit_seconds;
  if (*lead) options.commit_lead_seconds = flags.commit_lead_seconds;
  if (*semantic_model) options.semantic.model_path = flags.semantic.model_path;
  if (!semantic_classes.empty()) {
    if (absl::Status s =
            ferret::server::LoadClassNames(semantic_classes, &options.semantic.class_names);
        !s.ok()) {
      std::fprintf(stderr, "ferretd: %s\n", std::string(s.message()).c_str());
      return 2;
    }
  }
  if (!token_file.empty()) {
    if (absl::Status s = ferret::server::LoadTokenFile(token_file, &options.tokens); !s.ok()) {
      std::fprintf(stderr, "ferretd: %s\n", std::string(s.message()).c_str());
      return 2;
    }
  }
  if (absl::Status s = options.Validate(); !s.ok()) {
    std::fprintf(stderr, "ferretd: %s\n", std::string(s.message()).c_str());
    return 2;
  }

  auto logger = spdlog::stdout_color_mt("ferretd");
  if (options.log_json) {
    logger->set_pattern(
        R"({"time":"%Y-%m-%dT%H:%M:%S.%e%z","level":"%l","logger":"%n","message":"%v"})");
  }
  logger->set_level(spdlog::level::from_str(options.log_level));
  spdlog::set_default_logger(logger);

  ferret::server::Ferretd server(options);
  if (absl::Status s = server.Start(); !s.ok()) {
    spdlog::critical("{}", std::string(s.message()));
    // A configuration that cannot work (a semantic model that does not load) and a store that
    // another ferretd holds are usage errors (2); a store or an address that cannot be had
    // right now is not (1).
    return s.code() == absl::StatusCode::kInvalidArgument ||
                   s.code() == absl::StatusCode::kFailedPrecondition
               ? 2
               : 1;
  }
  const std::string host = options.listen.substr(0, options.listen.rfind(':'));
  spdlog::info("ferretd listening on {}:{} ({}; {}), store {}, {} sessions restored", host,
               server.port(), options.tls_cert.empty() ? "plaintext" : "TLS",
               options.tokens.empty() ? "no auth" : "bearer tokens",
               ferret::server::RedactedStore(options.store), server.restored_sessions());
  if (!options.semantic.model_path.empty()) {
    spdlog::info("semantic detector {} ({} classes) for sessions that name a target class",
                 options.semantic.model_path, options.semantic.class_names.size());
  }
  if (options.tokens.empty() && options.tls_cert.empty() && options.listens_on_loopback()) {
    spdlog::info("no TLS and no tokens configured: serving loopback only");
  }
  if (server.metrics_port() != 0) {
    const std::string metrics_host =
        options.metrics_listen.substr(0, options.metrics_listen.rfind(':'));
    spdlog::info("metrics at http://{}:{}/metrics{}", metrics_host, server.metrics_port(),
                 options.tokens.empty() ? "" : " (basic auth: an operator's name and token)");
  }
  if (!metrics_port_file.empty()) {
    std::ofstream(metrics_port_file) << server.metrics_port() << "\n";
  }
  if (!port_file.empty()) {
    std::ofstream(port_file) << server.port() << "\n";
  }
  int signal = 0;
  sigwait(&signals, &signal);
  spdlog::info("signal {}: draining (up to {} s)", signal, options.drain_seconds);
  server.Drain();
  spdlog::info("ferretd stopped");
  return 0;
}
