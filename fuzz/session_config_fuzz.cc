// SessionConfig conversion and model construction: what CreateSession does with a client's
// config before anything is stored.
#include <cstddef>
#include <cstdint>

#include "ferret/v1/session.pb.h"
#include "planner/object_search/search_session.h"
#include "server/convert/session_config_convert.h"
#include "server/session/session_perception.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  ferret::v1::SessionConfig config;
  if (!config.ParseFromArray(data, static_cast<int>(size))) return 0;
  auto domain = ferret::server::FromProto(config, ferret::server::InputLimits{});
  if (!domain.ok()) return 0;
  (void)ferret::server::Complete(config, *domain);
  auto session = ferret::planner::object_search::SearchSession::Create(
      domain->workspace, domain->options, config.seed());
  if (!session.ok()) return 0;
  (void)ferret::server::MakePerception(config, *domain, {});
  return 0;
}
