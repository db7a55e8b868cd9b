# ferret_planner: the generic online POMDP engine and the object-search model. Depends on Eigen,
# spdlog and abseil only; never on gRPC or protobuf (checked by ferret_forbid_links).
add_library(ferret_planner INTERFACE)
add_library(ferret::planner ALIAS ferret_planner)
target_include_directories(ferret_planner INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(ferret_planner INTERFACE Eigen3::Eigen spdlog::spdlog absl::status
                      absl::statusor)
target_compile_features(ferret_planner INTERFACE cxx_std_20)
