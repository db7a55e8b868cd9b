// Scene YAML parsing (ferret-sim, ferret-bench and the tests read scenes users write), the
// session config a client makes of it, and the simulated world's first observation.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "client/convert/scene_convert.h"
#include "sim/measurement_world.h"
#include "sim/scene_yaml.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto scene =
      ferret::sim::ParseSceneYaml(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!scene.ok()) return 0;
  (void)ferret::client::SessionConfigFor(*scene);
  auto world = ferret::sim::MeasurementWorld::Create(*scene, {}, 1);
  if (!world.ok()) return 0;
  (void)(*world)->Observe();
  return 0;
}
