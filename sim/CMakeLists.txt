# ferret_sim: the simulated world, used by the clients, the benchmarks and the tests: scenes and
# their YAML format, the measurement-level world and its episode loop, and the sensor-level
# renderer with its textures. No gRPC: client/sim/ is the gRPC driver of a simulated robot.
add_library(ferret_sim STATIC
  scene.cc
  scene_yaml.cc
  measurement_world.cc
  search_episode.cc
  render/texture.cc
  render/scene_renderer.cc
)
add_library(ferret::sim ALIAS ferret_sim)
ferret_target_defaults(ferret_sim)
target_include_directories(ferret_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(ferret_sim SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(ferret_sim
  PUBLIC ferret_world ferret_planner ferret_perception Eigen3::Eigen absl::status absl::statusor
  PRIVATE fmt::fmt yaml-cpp ${OpenCV_LIBS})
