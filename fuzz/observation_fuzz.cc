// Observation conversion and one belief update with a short search: a measurement-level Step.
#include <cstddef>
#include <cstdint>

#include "fuzz/fuzz_session.h"
#include "planner/object_search/search_session.h"
#include "planner/stop_condition.h"
#include "server/convert/observation_convert.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const ferret::server::DomainConfig& domain = ferret::fuzz::FuzzDomain(false);
  ferret::v1::Observation observation;
  if (!observation.ParseFromArray(data, static_cast<int>(size))) return 0;
  auto measurement = ferret::server::FromProto(observation, domain.workspace, {});
  if (!measurement.ok()) return 0;
  auto session =
      ferret::planner::object_search::SearchSession::Create(domain.workspace, domain.options, 7);
  if (!session.ok()) __builtin_trap();  // the fixed config always makes one
  (void)(*session)->Step(*measurement, ferret::planner::StopCondition::Simulations(20));
  return 0;
}
