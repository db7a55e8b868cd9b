# ferret_client: the robot-side client library (connection, the Connect-stream session, sensor
# frame packing, scene conversion) and the gRPC driver of the simulated robot (sim/ is its
# world) that ferret-sim, ferret-bench and the tests drive.
add_library(ferret_client STATIC
  connection.cc
  robot_session.cc
  sensor_frame_packing.cc
  convert/scene_convert.cc
  convert/proto_json.cc
  sim/simulated_robot.cc
  sim/remote_episode.cc
  sim/recording.cc
  sim/replay.cc
)
add_library(ferret::client ALIAS ferret_client)
ferret_target_defaults(ferret_client)
target_include_directories(ferret_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ferret_client
  PUBLIC ferret_proto ferret_planner ferret_sim Eigen3::Eigen gRPC::grpc++ absl::status
         absl::statusor
  PRIVATE fmt::fmt nlohmann_json::nlohmann_json)

add_executable(ferret-sim sim/ferret_sim_main.cc)
ferret_target_defaults(ferret-sim)
target_link_libraries(ferret-sim
  PRIVATE ferret_client ferret_cli_render fmt::fmt CLI11::CLI11 nlohmann_json::nlohmann_json)

# The simulated world over a pipe, for clients in other languages (client/python).
add_executable(ferret-world sim/ferret_world_main.cc)
ferret_target_defaults(ferret-world)
target_link_libraries(ferret-world PRIVATE ferret_client CLI11::CLI11 nlohmann_json::nlohmann_json)

# A real tabletop cloud as a one-frame recording (for ferret-sim --replay).
add_executable(ferret-wrap-pcd sim/ferret_wrap_pcd_main.cc)
ferret_target_defaults(ferret-wrap-pcd)
target_link_libraries(ferret-wrap-pcd
  PRIVATE ferret_client ferret_perception CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(ferret-loadbench bench/ferret_loadbench_main.cc)
ferret_target_defaults(ferret-loadbench)
target_compile_definitions(ferret-loadbench PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(ferret-loadbench
  PRIVATE ferret_client fmt::fmt CLI11::CLI11 nlohmann_json::nlohmann_json)

# ferret: the operator CLI.
add_library(ferret_cli_render STATIC cli/render.cc cli/belief_map.cc)
ferret_target_defaults(ferret_cli_render)
target_link_libraries(ferret_cli_render PUBLIC ferret_proto PRIVATE ferret_client fmt::fmt)
target_include_directories(ferret_cli_render PUBLIC ${PROJECT_SOURCE_DIR})
add_executable(ferret cli/ferret_main.cc)
ferret_target_defaults(ferret)
target_link_libraries(ferret PRIVATE ferret_client ferret_cli_render fmt::fmt CLI11::CLI11)

add_executable(ferret-bench bench/ferret_bench_main.cc bench/bench_trials.cc bench/bench_report.cc)
ferret_target_defaults(ferret-bench)
target_compile_definitions(ferret-bench PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(ferret-bench
  PRIVATE ferret_client fmt::fmt CLI11::CLI11 nlohmann_json::nlohmann_json)

# The Python client (client/python): its generated stubs and its tests.
add_subdirectory(python)
add_subdirectory(ros)
