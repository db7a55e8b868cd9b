# ferret_world: the types planner, perception and the simulator all speak: geometry, the
# camera, the workspace, measurements, the random generator and the byte codec of snapshots.
# Depends on Eigen, abseil and fmt only.
add_library(ferret_world STATIC
  geometry.cc
  camera.cc
  workspace.cc
)
add_library(ferret::world ALIAS ferret_world)
ferret_target_defaults(ferret_world)
target_include_directories(ferret_world PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ferret_world
  PUBLIC Eigen3::Eigen absl::status absl::statusor
  PRIVATE fmt::fmt)
