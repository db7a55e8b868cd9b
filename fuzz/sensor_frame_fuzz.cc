// Sensor-frame decoding (cloud, PNG/JPEG or raw image, intrinsics, pose) and the perception
// pipeline on the frame, from a fresh session's perception state each run.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "fuzz/fuzz_session.h"
#include "server/convert/sensor_frame_convert.h"
#include "server/session/session_perception.h"

namespace {

struct Perception {
  std::unique_ptr<ferret::perception::Pipeline> pipeline;
  std::string empty_state;
};

Perception& Shared() {
  static Perception p = [] {
    Perception made;
    auto pipeline = ferret::server::MakePerception(ferret::fuzz::FuzzConfig(true),
                                                   ferret::fuzz::FuzzDomain(true), {});
    if (!pipeline.ok()) __builtin_trap();
    made.pipeline = *std::move(pipeline);
    made.empty_state = made.pipeline->SaveState();
    return made;
  }();
  return p;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const ferret::server::DomainConfig& domain = ferret::fuzz::FuzzDomain(true);
  Perception& perception = Shared();
  ferret::v1::Observation observation;
  if (!observation.ParseFromArray(data, static_cast<int>(size))) return 0;
  auto frame = ferret::server::SensorFrameFromProto(observation, domain.workspace, {}, {}, {});
  if (!frame.ok()) return 0;
  if (!perception.pipeline->RestoreState(perception.empty_state).ok()) __builtin_trap();
  (void)perception.pipeline->Process(frame->frame);
  return 0;
}
