# ferret_service: sessions, planning work, persistence, limits and the gRPC glue (proto <->
# domain conversion); ferretd only parses flags and wires it together.
add_library(ferret_service STATIC
  grpc_status.cc
  convert/point_cloud_convert.cc
  convert/geometry_convert.cc
  convert/input_limits.cc
  convert/session_config_convert.cc
  convert/observation_convert.cc
  convert/sensor_frame_convert.cc
  convert/action_convert.cc
  convert/belief_convert.cc
  convert/belief_picture.cc
  convert/plan_stats_convert.cc
  convert/budget_convert.cc
  store/session_store.cc
  store/sqlite_session_store.cc
  store/postgres_session_store.cc
  store/open_store.cc
  store/snapshot_codec.cc
  store/store_lock.cc
  metrics/latency_recorder.cc
  metrics/prometheus_collector.cc
  metrics/metrics_endpoint.cc
  work/perception_workers.cc
  work/planning_pool.cc
  work/checkpointer.cc
  work/store_writer.cc
  work/commit_lead.cc
  work/memory_trimmer.cc
  work/malloc_tuning.cc
  auth/authenticator.cc
  session/server_session.cc
  session/session_step.cc
  session/step_commit.cc
  session/session_recovery.cc
  session/session_snapshot.cc
  session/session_perception.cc
  session/step_override.cc
  session/step_record.cc
  session/event_feed.cc
  session/redo_log.cc
  session/redo_record.cc
  session/observation_packing.cc
  session/session_registry.cc
  ferret_service.cc
  server_options.cc
  ferretd.cc
)
add_library(ferret::service ALIAS ferret_service)
ferret_target_defaults(ferret_service)
target_include_directories(ferret_service PUBLIC ${PROJECT_SOURCE_DIR})
# OpenCV's headers stay private: only belief_picture.cc draws.
target_include_directories(ferret_service SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(ferret_service
  PUBLIC ferret_proto ferret_planner ferret_perception absl::status absl::statusor
         absl::synchronization gRPC::grpc++
  PRIVATE fmt::fmt spdlog::spdlog SQLite::SQLite3 PkgConfig::PQXX zstd::libzstd_shared yaml-cpp gRPC::grpc++_reflection
          opencv_core opencv_imgproc opencv_imgcodecs OpenSSL::Crypto
          prometheus-cpp::core prometheus-cpp::pull)

add_executable(ferretd ferretd_main.cc)
ferret_target_defaults(ferretd)
target_link_libraries(ferretd PRIVATE ferret_service spdlog::spdlog CLI11::CLI11)
