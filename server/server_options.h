// ServerOptions: everything ferretd is configured with, from a YAML file (--config) and flags
// that override it. Validate() names the field, the value and the rule.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "perception/yolo_detector.h"
#include "server/auth/authenticator.h"
#include "server/session/session_registry.h"

namespace ferret::server {

struct ServerOptions {
  std::string listen = "127.0.0.1:50051";  // HOST:PORT; port 0 picks a free one
  std::string store = "ferret.db";         // SQLite file, or a postgresql:// URI (open_store.h)
  // Replicas sharing a PostgreSQL store (postgres_session_store.h): this ferretd's id, unique
  // among them ("": the only ferretd of its store), and how long a session stays held by a
  // replica that stopped renewing its lease (paused, cut off; a killed one's go at once).
  std::string replica_id;
  double lease_seconds = 5.0;
  // Prometheus metrics over HTTP at http://HOST:PORT/metrics (metrics_endpoint.h); empty: off.
  // Beyond loopback as `listen`: only with tokens (scrapes then authenticate as an operator)
  // or allow_insecure_remote.
  std::string metrics_listen;
  int workers = 0;             // planning workers; 0 = one per core
  int max_queued_steps = 256;  // steps waiting for a worker
  // How far below the other threads (answering robots, perceiving, storing) the planning
  // workers run, as a Linux nice value: on a server whose cores all plan, a step's conversion,
  // commit and reply, and other sessions' perception, are then not kept waiting behind
  // searches, whose time is their budget anyway (the searches get what the rest leaves, as
  // many simulations per step as at 5). Every step plans on a worker. 0: planning at normal
  // priority, on the step's own thread when a slot is free (no hand-off, ~0.15 ms less per
  // step).
  int planning_nice = 19;
  // Threads that run the sessions' perception (perception_workers.h): at most this many frames
  // are perceived at once, the others wait in arrival order. 0: one per planning worker.
  int perception_threads = 0;
  // Each open stream holds one of gRPC's threads: WatchSession streams one principal may hold
  // open at once, and gRPC's threads for all calls together (its ResourceQuota; beyond,
  // RESOURCE_EXHAUSTED before the call reaches ferret).
  int max_watches_per_principal = 32;
  int max_rpc_threads = 2048;
  // Sessions, tree memory, threads, restores, and every client-controlled number and size
  // (limits.input, server/convert/input_limits.h), with their defaults there.
  RegistryLimits limits;
  int max_message_bytes = 64 << 20;
  double deadline_margin = 0.05;  // seconds kept before a call's deadline
  double drain_seconds = 10.0;    // SIGTERM: in-flight calls get this long to finish
  // Planning seconds a restart may re-execute per session: steps are committed with a redo
  // record and snapshotted in the background until then (server_session.h); 0 snapshots
  // every step before its reply.
  double redo_limit_seconds = 2.0;
  // A step committed with its redo record stores it at least this long before its planning
  // deadline, while the search finishes a simulation count fixed then (server_session.h);
  // longer when recent records took longer to store (commit_lead.h). 0 stores it after the
  // search.
  double commit_lead_seconds = 0.005;
  // A search whose client went away (a broken connection, a proxy that cut its stream) runs on
  // this long, so that the robot, which reconnects and resends, is answered with the search of
  // its whole budget; past it the search ends and the step is not stored (a later resend plans
  // it afresh), unless its count was committed: then it runs to that count.
  double gone_client_grace_seconds = 2.0;
  // TLS: PEM files. A client CA turns on mutual TLS (clients must present a certificate).
  std::string tls_cert;
  std::string tls_key;
  std::string tls_client_ca;
  // Bearer tokens -> principals; empty: auth off.
  std::map<std::string, TokenEntry> tokens;
  // Refuse to listen on a non-loopback address without tokens (with or without TLS) unless
  // set.
  bool allow_insecure_remote = false;
  // The optional semantic detector for sensor frames (perception/yolo_detector.h): a YOLOv5
  // ONNX model and its class names. Sessions whose target names a class of it
  // (TargetDescription.class_name) average its scores with SIFT's; each such session loads
  // its own copy of the network (OpenCV's are not shared between threads).
  perception::YoloOptions semantic;
  std::string log_level = "info";  // trace, debug, info, warn, error
  bool log_json = false;

  absl::Status Validate() const;
  bool listens_on_loopback() const;
};

// Whether HOST:PORT names a loopback host (127.0.0.1, localhost, ::1).
bool IsLoopbackAddress(const std::string& host_port);

// Reads the YAML config file (keys as the fields above, RegistryLimits' and InputLimits' at the
// top level by their field names, e.g. max_labels: 64; tokens as a list of
// {token, name, role: robot|operator}; semantic as {model, classes: [...] or classes_file,
// input_size, confidence, nms_iou}). INVALID_ARGUMENT names the key; unknown keys are refused
// so that a typo is not silently ignored.
absl::StatusOr<ServerOptions> LoadServerConfig(const std::string& path, ServerOptions base = {});

// A token file: one "role name token" per line (role robot or operator), '#' comments.
absl::Status LoadTokenFile(const std::string& path, std::map<std::string, TokenEntry>* tokens);

// A class-names file as YOLO exports ship it (coco.names): one name per line, in class order.
absl::Status LoadClassNames(const std::string& path, std::vector<std::string>* names);

// Loads the semantic model and runs it once on a blank image: INVALID_ARGUMENT when it does not
// load or its output is not a YOLOv5 head with as many classes as names. OK without a model.
absl::Status CheckSemanticModel(const perception::YoloOptions& semantic);

}  // namespace ferret::server
