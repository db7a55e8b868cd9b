#include "client/connection.h"

#include <cstdlib>
#include <fstream>
#include <sstream>

#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/channel_arguments.h>

namespace ferret::client {
namespace {

absl::StatusOr<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::InvalidArgumentError("cannot read '" + path + "'");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void FromEnv(const char* name, std::string* field) {
  const char* v = std::getenv(name);
  if (v != nullptr && *v != '\0') *field = v;
}

}  // namespace

ConnectionOptions ConnectionOptions::FromEnvironment() {
  ConnectionOptions o;
  FromEnv("FERRET_SERVER", &o.server);
  FromEnv("FERRET_TOKEN", &o.token);
  FromEnv("FERRET_TLS_CA", &o.tls_ca);
  FromEnv("FERRET_TLS_CERT", &o.tls_cert);
  FromEnv("FERRET_TLS_KEY", &o.tls_key);
  return o;
}

absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(const ConnectionOptions& options) {
  std::shared_ptr<grpc::ChannelCredentials> credentials;
  if (options.tls || !options.tls_ca.empty() || !options.tls_cert.empty()) {
    grpc::SslCredentialsOptions ssl;
    if (!options.tls_ca.empty()) {
      auto ca = ReadFile(options.tls_ca);
      if (!ca.ok()) return ca.status();
      ssl.pem_root_certs = *ca;
    }
    if (!options.tls_cert.empty()) {
      auto cert = ReadFile(options.tls_cert);
      auto key = ReadFile(options.tls_key);
      if (!cert.ok()) return cert.status();
      if (!key.ok()) return key.status();
      ssl.pem_cert_chain = *cert;
      ssl.pem_private_key = *key;
    }
    credentials = grpc::SslCredentials(ssl);
  } else {
    credentials = grpc::InsecureChannelCredentials();
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(options.max_message_bytes);
  args.SetMaxSendMessageSize(options.max_message_bytes);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, 30'000);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 10'000);
  // gRPC's own reconnect backoff grows to 120 s: after a server restart of ~20 s the channel
  // would stay down long after the server is back. Capped, it tries again every 2 s at most.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 250);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 2'000);
  return grpc::CreateCustomChannel(options.server, credentials, args);
}

void Authorize(const ConnectionOptions& options, grpc::ClientContext* context) {
  if (!options.token.empty()) context->AddMetadata("authorization", "Bearer " + options.token);
}

void RouteTo(const std::string& key, grpc::ClientContext* context) {
  if (!key.empty()) context->AddMetadata(kSessionHeader, key);
}

absl::Status FromGrpc(const grpc::Status& s) {
  return {static_cast<absl::StatusCode>(s.error_code()), s.error_message()};
}

}  // namespace ferret::client
