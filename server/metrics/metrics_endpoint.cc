#include "server/metrics/metrics_endpoint.h"

#include <exception>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <prometheus/exposer.h>

namespace ferret::server {

absl::StatusOr<std::unique_ptr<MetricsEndpoint>> MetricsEndpoint::Start(const std::string& listen,
                                                                        MetricsSources sources,
                                                                        const Authenticator* auth) {
  std::unique_ptr<MetricsEndpoint> endpoint(new MetricsEndpoint());
  endpoint->collector_ = MakeMetricsCollector(std::move(sources));
  try {
    // civetweb takes "HOST:PORT" as its listening port; one thread answers a scraper or two.
    endpoint->exposer_ = std::make_unique<prometheus::Exposer>(listen, 2);
  } catch (const std::exception& e) {
    return absl::UnavailableError(fmt::format("cannot serve metrics on {}: {}", listen, e.what()));
  }
  if (auth != nullptr && auth->enabled()) {
    endpoint->exposer_->RegisterAuth(
        [auth](const std::string& user, const std::string& password) {
          absl::StatusOr<Principal> who = auth->Authenticate("Bearer " + password);
          return who.ok() && who->role == Role::kOperator && who->name == user;
        },
        "ferretd metrics");
  }
  endpoint->exposer_->RegisterCollectable(endpoint->collector_);
  const std::vector<int> ports = endpoint->exposer_->GetListeningPorts();
  if (ports.empty()) {
    return absl::UnavailableError(fmt::format("cannot serve metrics on {}: not bound", listen));
  }
  endpoint->port_ = ports.front();
  return endpoint;
}

MetricsEndpoint::~MetricsEndpoint() = default;

}  // namespace ferret::server
