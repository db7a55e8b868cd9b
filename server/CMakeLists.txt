# ferret_service: sessions, planning work, persistence, limits and the gRPC glue (proto <->
# domain conversion). The ferretd executable will only parse flags and wire this library.
add_library(ferret_service STATIC
  grpc_status.cc
  convert/point_cloud_convert.cc
)
add_library(ferret::service ALIAS ferret_service)
ferret_target_defaults(ferret_service)
target_include_directories(ferret_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ferret_service
  PUBLIC ferret_proto ferret_planner ferret_perception absl::status absl::statusor gRPC::grpc++
  PRIVATE fmt::fmt spdlog::spdlog SQLite::SQLite3)
