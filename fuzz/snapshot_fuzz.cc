// Snapshot decoding as a restore does it: zstd (when the input is compressed), the perception
// state and the domain session, then one step of the restored session.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "fuzz/fuzz_session.h"
#include "planner/object_search/search_session.h"
#include "planner/stop_condition.h"
#include "server/convert/observation_convert.h"
#include "server/session/session_perception.h"
#include "server/session/session_snapshot.h"
#include "server/store/snapshot_codec.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const ferret::server::DomainConfig& domain = ferret::fuzz::FuzzDomain(false);
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  // Both the stored (compressed) form and the bytes inside it, so that mutations reach the
  // decoders behind zstd.
  std::string bytes(input);
  if (input.substr(0, 4) == std::string_view("FZ1\0", 4)) {
    auto decompressed = ferret::server::DecompressSnapshot(input);
    if (!decompressed.ok()) return 0;
    bytes.assign(decompressed->begin(), decompressed->end());
  }
  std::string perception_state;
  std::string_view session_bytes;
  if (!ferret::server::SplitSessionSnapshot("fuzz", bytes, &perception_state, &session_bytes)
           .ok()) {
    return 0;
  }
  if (!perception_state.empty()) {
    auto pipeline = ferret::server::MakePerception(ferret::fuzz::FuzzConfig(false), domain, {});
    if (!pipeline.ok()) __builtin_trap();
    (void)(*pipeline)->RestoreState(perception_state);
  }
  auto session = ferret::planner::object_search::SearchSession::Restore(
      domain.workspace, domain.options, 7, session_bytes);
  if (!session.ok()) return 0;
  static const ferret::v1::Observation observation = ferret::fuzz::FuzzMeasurements();
  auto measurement = ferret::server::FromProto(observation, domain.workspace, {});
  if (!measurement.ok()) __builtin_trap();
  (void)(*session)->Step(*measurement, ferret::planner::StopCondition::Simulations(20));
  return 0;
}
