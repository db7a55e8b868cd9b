# ferret_client: the robot-side client library (and, later, ferret, ferret-sim, ferret-bench).
add_library(ferret_client STATIC
  sensor_frame_packing.cc
)
add_library(ferret::client ALIAS ferret_client)
ferret_target_defaults(ferret_client)
target_include_directories(ferret_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ferret_client PUBLIC ferret_proto Eigen3::Eigen gRPC::grpc++)
