// How a client reaches ferretd: address, TLS, bearer token, message size. Every ferret program
// (the robot library, ferret-sim, ferret-bench, the operator CLI) takes these the same way,
// from flags or from the environment (FERRET_SERVER, FERRET_TOKEN, FERRET_TLS_CA,
// FERRET_TLS_CERT, FERRET_TLS_KEY).
#pragma once

#include <memory>
#include <string>

#include <grpcpp/channel.h>
#include <grpcpp/client_context.h>

#include "absl/status/statusor.h"

namespace ferret::client {

struct ConnectionOptions {
  std::string server = "127.0.0.1:50051";  // HOST:PORT
  std::string token;                       // sent as "authorization: Bearer <token>"
  bool tls = false;                        // also on when tls_ca is set
  std::string tls_ca;    // PEM file of the CA that signed the server; empty: system roots
  std::string tls_cert;  // client certificate and key (PEM files) for mutual TLS
  std::string tls_key;
  int max_message_bytes = 64 << 20;  // a 640x480 sensor frame needs ~6 MiB

  // Defaults overridden by the environment variables above (empty ones are ignored).
  static ConnectionOptions FromEnvironment();
};

// A channel with keepalive (a ping every 30 s while calls are in flight, matching ferretd's
// permitted ping rate). INVALID_ARGUMENT when a TLS file cannot be read.
absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(const ConnectionOptions& options);

// The same code and message as an absl::Status (gRPC's codes are absl's).
absl::Status FromGrpc(const grpc::Status& status);

// Adds the bearer token (when set) to a call.
void Authorize(const ConnectionOptions& options, grpc::ClientContext* context);

// The metadata header a proxy in front of ferretd replicas routes by (docker/haproxy.cfg:
// consistent hashing on it): a session's calls carry its id, a CreateSession its request id.
inline constexpr const char* kSessionHeader = "x-ferret-session";
// Adds kSessionHeader with `key` to a call (nothing for an empty key).
void RouteTo(const std::string& key, grpc::ClientContext* context);

}  // namespace ferret::client
