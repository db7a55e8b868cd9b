// The scene YAML format, shared by the measurement-level world, the sensor-level simulator and
// the benchmark suites in scenes/. Every length in metres, every angle in radians, map frame.
//
//   name: hidden_2
//   robot: fetch                     # or stretch; or a mapping: {model: fetch, arm_reach: 0.8}
//   workspace:
//     bounds: {min: [0.6, -0.6, 0.0], max: [1.4, 0.6, 1.5]}
//     furniture:
//       - {name: table, kind: table, center: [1.0, 0.0, 0.35], size: [0.8, 1.2, 0.7], yaw: 0}
//       - {name: shelf, kind: shelf, center: [...], size: [...], levels: [0.4, 0.8], board: 0.02}
//     base_poses:   [{name: front, pose: [0.0, 0.0, 0.0]}]       # x, y, yaw
//     head_presets: [{name: center, pan: 0.0, tilt: 0.45}]
//     lift_levels:  [{name: low, height: 0.0}]
//     initial: {base: 0, head: 0, lift: 0}                       # optional
//   objects:
//     - {name: cup, shape: cylinder, center: [1.2, 0.1, 0.76], size: [0.08, 0.08, 0.12],
//        yaw: 0, class: cup, movable: true, heavy: false}
//   target: cup
//
// Errors name the offending key path, e.g. "objects[2].size: needs 3 numbers".
#pragma once

#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "sim/scene.h"

namespace ferret::sim {

// Parses and validates (Scene::Validate) a scene. INVALID_ARGUMENT with the key path on error.
absl::StatusOr<Scene> ParseSceneYaml(std::string_view text);
// Reads `path` and parses it; NOT_FOUND when the file cannot be read.
absl::StatusOr<Scene> LoadSceneFile(const std::string& path);

}  // namespace ferret::sim
