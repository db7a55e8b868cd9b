# One gtest binary per module, mirroring the source tree. Tests are discovered with
# gtest_discover_tests so that ctest lists (and can filter) every single test.

# ferret_add_test(NAME SOURCES src... LIBS lib...)
function(ferret_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;FIXTURES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  ferret_target_defaults(${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "FERRET_TEST_DATA=${CMAKE_BINARY_DIR}/test-data"
                                  FIXTURES_REQUIRED "${ARG_FIXTURES}")
endfunction()

# Real data from Debian packages, fetched before the tests that need it (ctest fixture).
add_test(NAME fetch_test_data
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/fetch-test-data.sh ${CMAKE_BINARY_DIR}/test-data)
set_tests_properties(fetch_test_data PROPERTIES FIXTURES_SETUP test_data)

ferret_add_test(proto_test
  SOURCES proto/round_trip_test.cc
  LIBS ferret_proto)

ferret_add_test(world_test
  SOURCES world/rng_test.cc world/geometry_test.cc world/byte_codec_test.cc
  LIBS ferret_world)

ferret_add_test(planner_test
  SOURCES
    planner/stats_test.cc
    planner/pomcp_options_test.cc
    planner/stop_condition_test.cc
    planner/action_list_test.cc
    planner/search_tree_test.cc
    planner/chunked_vector_test.cc
    planner/page_memory_test.cc
    planner/thread_team_test.cc
    planner/trajectory_store_test.cc
    planner/pomcp_test.cc
    planner/domains/domains_test.cc
    planner/object_search/object_search_model_test.cc
    planner/object_search/grid_world_test.cc
    planner/object_search/search_session_test.cc
    planner/object_search/search_session_snapshot_test.cc
    planner/object_search/reuse_bound_test.cc
  LIBS ferret_planner ferret_sim)
target_include_directories(planner_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(planner_test PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

ferret_add_test(perception_test
  SOURCES perception/point_cloud_test.cc perception/pipeline_test.cc perception/real_data_test.cc
          perception/yolo_detector_test.cc perception/moveability_association_test.cc
          perception/cluster_split_test.cc perception/cloud_normalize_test.cc
  LIBS ferret_perception ferret_sim
  FIXTURES test_data)
target_compile_definitions(perception_test PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# pcl_bridge.h is meant for perception's own translation units; its test needs PCL's headers.
target_include_directories(perception_test SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(perception_test PRIVATE ${PCL_LIBRARIES})

ferret_add_test(server_test
  SOURCES server/grpc_status_test.cc server/convert/point_cloud_convert_test.cc
          server/convert/depth_image_convert_test.cc
          server/convert/planner_kind_convert_test.cc server/convert/session_config_convert_test.cc
          server/store/snapshot_codec_test.cc server/store/sqlite_session_store_test.cc
          server/session/redo_record_test.cc server/session/observation_packing_test.cc
          server/session/server_session_test.cc server/session/sensor_redo_test.cc
          server/session/event_feed_test.cc
          server/work/checkpointer_test.cc
          server/work/store_writer_test.cc server/work/planning_pool_test.cc
          server/work/perception_workers_test.cc
          server/work/commit_lead_test.cc server/work/memory_trimmer_test.cc
          server/work/malloc_tuning_test.cc
          server/metrics/latency_recorder_test.cc server/convert/belief_picture_test.cc
  LIBS ferret_service ferret_client SQLite::SQLite3 opencv_core opencv_imgcodecs)
target_compile_definitions(server_test PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# A real ferretd process on loopback with its SQLite store, driven through the client library.
ferret_add_test(ferretd_test
  SOURCES server/integration/ferretd_test.cc server/integration/metrics_test.cc
          server/integration/ferretd_process.cc
  LIBS ferret_bad_input SQLite::SQLite3
  FIXTURES test_data)
target_include_directories(ferretd_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(ferretd_test PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                FERRETD_PATH="$<TARGET_FILE:ferretd>")
add_dependencies(ferretd_test ferretd)

# The PostgreSQL store against a throw-away server (initdb + pg_ctl into a temporary
# directory), and a real ferretd on it killed and restarted.
# Replicas on it: leases, take-overs and fencing, and three ferretd behind the shipped HAProxy
# config with ferret-bench through it while one replica is killed and another paused.
ferret_add_test(postgres_store_test
  SOURCES server/store/postgres_session_store_test.cc server/store/temp_postgres.cc
          server/integration/postgres_ferretd_test.cc server/integration/replica_failover_test.cc
          server/integration/ferretd_process.cc
  LIBS ferret_service ferret_bad_input ferret_client nlohmann_json::nlohmann_json PkgConfig::PQXX)
target_include_directories(postgres_store_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(postgres_store_test PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                       FERRETD_PATH="$<TARGET_FILE:ferretd>"
                                                       FERRET_BENCH_PATH="$<TARGET_FILE:ferret-bench>")
add_dependencies(postgres_store_test ferretd ferret-bench)

# ferretd against a misbehaving client: the bad-input matrix, input limits, searches that must
# stop and restores that must not loop.
add_library(ferret_bad_input STATIC server/integration/bad_input_matrix.cc
                                    server/integration/rpc_helpers.cc)
ferret_target_defaults(ferret_bad_input)
target_include_directories(ferret_bad_input PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(ferret_bad_input PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(ferret_bad_input PUBLIC ferret_client protobuf::libprotobuf GTest::gtest
                                       PRIVATE fmt::fmt)
ferret_add_test(ferretd_hardening_test
  SOURCES server/integration/hardening_test.cc server/integration/ferretd_process.cc
  LIBS ferret_bad_input ferret_perception SQLite::SQLite3)
target_include_directories(ferretd_hardening_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(ferretd_hardening_test PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                          FERRETD_PATH="$<TARGET_FILE:ferretd>")
add_dependencies(ferretd_hardening_test ferretd)
# The same matrix in a loop, for a load benchmark to run beside (README, "Limits and hardening").
add_executable(ferret-misbehave server/integration/misbehave_main.cc)
ferret_target_defaults(ferret-misbehave)
target_link_libraries(ferret-misbehave PRIVATE ferret_bad_input CLI11::CLI11 fmt::fmt)

# The operator CLI (driven in tmux), ferret-bench and the docker/ files' programs and
# arguments, against a real ferretd.
ferret_add_test(ferret_cli_test
  SOURCES client/cli/ferret_watch_test.cc client/bench/ferret_bench_test.cc
          client/deploy/docker_files_test.cc server/integration/ferretd_process.cc
  LIBS ferret_client ferret_cli_render nlohmann_json::nlohmann_json yaml-cpp
  FIXTURES test_data)
target_include_directories(ferret_cli_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(ferret_cli_test PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                   FERRETD_PATH="$<TARGET_FILE:ferretd>"
                                                   FERRET_CLI_PATH="$<TARGET_FILE:ferret>"
                                                   FERRET_BENCH_PATH="$<TARGET_FILE:ferret-bench>"
                                                   FERRET_BUILD_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(ferret_cli_test ferretd ferret ferret-bench ferret-sim ferret-loadbench
                 ferret-wrap-pcd)

# docker/k8s's manifests through kubectl's client-side dry run (no cluster: a fake discovery
# server). kubectl is not a build dependency (Debian 12's kubernetes-client conflicts with
# other kubectl packages), so the test exists only where one is installed.
find_program(KUBECTL kubectl)
if(KUBECTL)
  add_test(NAME k8s_manifests_dry_run
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/client/deploy/k8s_dry_run.sh ${KUBECTL}
                   ${PROJECT_SOURCE_DIR})
else()
  message(STATUS "kubectl not found: docker/k8s's dry-run test (k8s_manifests_dry_run) is not "
                 "built; install kubectl (e.g. Debian's kubernetes-client) to run it")
endif()

ferret_add_test(client_test
  SOURCES client/sensor_frame_packing_test.cc client/convert/scene_convert_test.cc
  LIBS ferret_client)

# The middleware-neutral half of the ROS bridge (client/ros/core), with or without ROS.
ferret_add_test(ros_core_test
  SOURCES client/ros/capture_convert_test.cc
  LIBS ferret_ros_core)
target_compile_definitions(ros_core_test PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

if(TARGET ferret_ros_adapter)
  # The ROS 1 adapter's conversions (C++17 like the adapter), without a master.
  add_executable(ros_adapter_test client/ros/ros_convert_test.cc)
  set_target_properties(ros_adapter_test PROPERTIES CXX_STANDARD 17)
  target_compile_options(ros_adapter_test PRIVATE ${FERRET_WARNING_FLAGS})
  target_include_directories(ros_adapter_test PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(ros_adapter_test PRIVATE ferret_ros_adapter GTest::gtest GTest::gtest_main)
  gtest_discover_tests(ros_adapter_test DISCOVERY_TIMEOUT 60)

  # The bridge end to end: a ROS master, ferretd, the simulated robot node, the bridge and
  # the goal sender as processes, and a recorded bag played back.
  ferret_add_test(ros_bridge_test
    SOURCES client/ros/ros_bridge_test.cc server/integration/ferretd_process.cc
    LIBS ferret_bad_input)
  target_include_directories(ros_bridge_test PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(ros_bridge_test PRIVATE
    FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}" FERRETD_PATH="$<TARGET_FILE:ferretd>"
    FERRET_ROS_BIN="$<TARGET_FILE_DIR:ferret_ros_bridge>"
    FERRET_ROS_PYTHONPATH="${CMAKE_BINARY_DIR}/client/ros/python")
  add_dependencies(ros_bridge_test ferretd ferret_ros_bridge ferret_sim_robot ferret_find_object)
endif()

ferret_add_test(sim_test
  SOURCES sim/scene_renderer_test.cc sim/scene_yaml_test.cc sim/measurement_world_test.cc
  LIBS ferret_sim)
target_compile_definitions(sim_test PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Links only the two gRPC-free libraries and checks at run time that no gRPC library was
# loaded: the configure-time graph check (ferret_forbid_links) seen from the other side.
ferret_add_test(layering_test
  SOURCES build/layering_test.cc
  LIBS ferret_planner ferret_perception)

# Smoke runs of the benchmark programs in their --quick modes: they must start, run and print
# a result (the figures themselves come from the full modes, see the README).
if(FERRET_BUILD_BENCHMARKS)
  add_test(NAME planbench_quick COMMAND ferret-planbench --quick --json)
  set_tests_properties(planbench_quick PROPERTIES PASS_REGULAR_EXPRESSION "\"mean_discounted_return\"")
  add_test(NAME planbench_quick_tag_threads COMMAND ferret-planbench --quick --domain tag --threads 2)
  set_tests_properties(planbench_quick_tag_threads PROPERTIES PASS_REGULAR_EXPRESSION "\\| tag \\|")
  # Both thread counts and the same-work comparison's table.
  add_test(NAME planbench_quick_thread_comparison
           COMMAND ferret-planbench --quick --threads 1,2 --scaling-plans 2)
  set_tests_properties(planbench_quick_thread_comparison PROPERTIES PASS_REGULAR_EXPRESSION
                       "\\| 500 sims \\| 2 \\|.*Same work.*\\| 2 \\| [0-9]+ \\| [0-9]+ \\| [0-9.]+ \\|")
  add_test(NAME searchbench_quick
           COMMAND ferret-searchbench --quick --planners gpomcp,gpomcp_ucb1,pomcp_f,pomcp
                   --scenes ${PROJECT_SOURCE_DIR}/scenes/table_2.yaml
                            ${PROJECT_SOURCE_DIR}/scenes/hidden_1.yaml)
  set_tests_properties(searchbench_quick PROPERTIES PASS_REGULAR_EXPRESSION "\\| hidden_1 \\| pomcp \\|")
  # A planner paired with itself: trial i of both runs the same seeds, so every difference is
  # exactly zero (fails when trials are paired out of order or with the wrong planner).
  add_test(NAME searchbench_pairs_trials_by_seed
           COMMAND ferret-searchbench --trials 4 --budget-sims 200 --jobs 2
                   --planners pomcp_f,gpomcp,pomcp_f --scenes ${PROJECT_SOURCE_DIR}/scenes/hidden_1.yaml)
  set_tests_properties(searchbench_pairs_trials_by_seed PROPERTIES PASS_REGULAR_EXPRESSION
                       "\\| hidden_1 \\| gpomcp \\| [-+][0-9.]+ \\+- [0-9.]+ \\| [0-9] / [0-9] / [0-9] \\|.*\\| hidden_1 \\| pomcp_f \\| \\+0\\.0 \\+- 0\\.0 \\| 0 / 0 / 4 \\|")
  # The summary alone: one line per planner over both scenes; the same planner paired with
  # itself differs by exactly zero, and no per-scene row is printed.
  add_test(NAME searchbench_summary_pools_the_scenes
           COMMAND ferret-searchbench --trials 2 --budget-sims 200 --jobs 2 --summary
                   --planners pomcp_f,gpomcp,pomcp_f --scenes ${PROJECT_SOURCE_DIR}/scenes/hidden_1.yaml
                   ${PROJECT_SOURCE_DIR}/scenes/table_2.yaml)
  set_tests_properties(searchbench_summary_pools_the_scenes PROPERTIES
                       PASS_REGULAR_EXPRESSION "summary over 2 scenes.*\\| gpomcp \\| [0-9.]+ \\| [0-9.]+ % \\| [-+][0-9.]+ \\+- [0-9.]+ \\| [0-9] / [0-9] \\|.*\\| pomcp_f \\| [0-9.]+ \\| [0-9.]+ % \\| \\+0\\.0 \\+- 0\\.0 \\| 0 / 0 \\|"
                       FAIL_REGULAR_EXPRESSION "\\| hidden_1 \\|")
  add_test(NAME searchbench_rejects_a_baseline_not_run
           COMMAND ferret-searchbench --quick --planners gpomcp --baseline pomcp
                   --scenes ${PROJECT_SOURCE_DIR}/scenes/table_2.yaml)
  set_tests_properties(searchbench_rejects_a_baseline_not_run PROPERTIES
                       PASS_REGULAR_EXPRESSION "--baseline 'pomcp' is not one of --planners")
  add_test(NAME searchbench_rejects_unknown_planner
           COMMAND ferret-searchbench --quick --planners alphazero
                   --scenes ${PROJECT_SOURCE_DIR}/scenes/table_2.yaml)
  set_tests_properties(searchbench_rejects_unknown_planner PROPERTIES
                       PASS_REGULAR_EXPRESSION "unknown planner .alphazero.")
endif()
