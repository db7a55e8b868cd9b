# ferret_planner: the generic online POMDP engine (POMCP with tree reuse, root parallelism and
# trajectory recording), its benchmark domains, and the object-search model. Depends on world/,
# Eigen, spdlog, fmt and abseil; never on gRPC or protobuf (checked by ferret_forbid_links).
add_library(ferret_planner STATIC
  stop_condition.cc
  pomcp_options.cc
  plan_result.cc
  search_tree.cc
  internal/thread_team.cc
  domains/rocksample.cc
  domains/tiger.cc
  domains/tag.cc
  object_search/grid_world.cc
  object_search/model_options.cc
  object_search/object_search_model.cc
  object_search/history_extension.cc
  object_search/planner_variant.cc
  object_search/search_session.cc
  object_search/search_session_snapshot.cc
)
add_library(ferret::planner ALIAS ferret_planner)
ferret_target_defaults(ferret_planner)
target_include_directories(ferret_planner PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ferret_planner
  PUBLIC ferret_world Eigen3::Eigen absl::status absl::statusor absl::flat_hash_map absl::hash
         absl::synchronization fmt::fmt
         Threads::Threads
  PRIVATE spdlog::spdlog)

add_subdirectory(bench)
