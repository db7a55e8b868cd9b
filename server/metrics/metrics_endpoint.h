// MetricsEndpoint: serves the Prometheus metrics (prometheus_collector.h) over HTTP at
// http://LISTEN/metrics, on its own address beside the gRPC port (ferretd --metrics-listen).
// With bearer tokens configured (ServerOptions::tokens) a scrape must authenticate with HTTP
// basic auth as an operator: the token's name as the user and the token as the password
// (Prometheus' `basic_auth` with `password_file`); any other scrape gets 401. Without tokens
// the address is loopback unless the server was told to allow it (ServerOptions::Validate).
//
// Thread-safety: scrapes are served on the endpoint's own threads and read their sources
// concurrently with everything else; the object itself is only created and destroyed.
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "server/auth/authenticator.h"
#include "server/metrics/prometheus_collector.h"

namespace prometheus {
class Exposer;
}

namespace ferret::server {

class MetricsEndpoint {
 public:
  // Binds `listen` (HOST:PORT, port 0: any free one) and serves. UNAVAILABLE naming the
  // address when it cannot be bound. `auth` is borrowed and must outlive the endpoint.
  static absl::StatusOr<std::unique_ptr<MetricsEndpoint>> Start(const std::string& listen,
                                                                MetricsSources sources,
                                                                const Authenticator* auth);
  ~MetricsEndpoint();
  MetricsEndpoint(const MetricsEndpoint&) = delete;
  MetricsEndpoint& operator=(const MetricsEndpoint&) = delete;

  int port() const { return port_; }

 private:
  MetricsEndpoint() = default;

  std::shared_ptr<prometheus::Collectable> collector_;
  std::unique_ptr<prometheus::Exposer> exposer_;  // after the collector: stops before it goes
  int port_ = 0;
};

}  // namespace ferret::server
