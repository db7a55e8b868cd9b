# libFuzzer targets (FERRET_FUZZ=ON with clang: the fuzz preset), one per input a client or a
# user controls; scripts/fuzz.sh builds them, writes their seed corpora (ferret-fuzz-seeds)
# and runs each for a given time.
add_library(ferret_fuzz_session STATIC fuzz_session.cc)
ferret_target_defaults(ferret_fuzz_session)
target_include_directories(ferret_fuzz_session PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(ferret_fuzz_session PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(ferret_fuzz_session PUBLIC ferret_service ferret_client)

set(FERRET_FUZZ_TARGETS session_config_fuzz observation_fuzz sensor_frame_fuzz scene_yaml_fuzz
    snapshot_fuzz)
foreach(target IN LISTS FERRET_FUZZ_TARGETS)
  add_executable(${target} ${target}.cc)
  ferret_target_defaults(${target})
  target_link_libraries(${target} PRIVATE ferret_fuzz_session)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()

# The ROS bridge's message conversions (C++17 like the adapter), when ROS is built.
if(TARGET ferret_ros_adapter)
  add_executable(ros_message_fuzz ros_message_fuzz.cc)
  set_target_properties(ros_message_fuzz PROPERTIES CXX_STANDARD 17)
  target_compile_options(ros_message_fuzz PRIVATE ${FERRET_WARNING_FLAGS})
  target_include_directories(ros_message_fuzz PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(ros_message_fuzz PRIVATE ferret_ros_adapter)
  target_link_options(ros_message_fuzz PRIVATE -fsanitize=fuzzer)
  list(APPEND FERRET_FUZZ_TARGETS ros_message_fuzz)
endif()

add_executable(ferret-fuzz-seeds make_seeds.cc)
ferret_target_defaults(ferret-fuzz-seeds)
target_compile_definitions(ferret-fuzz-seeds PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(ferret-fuzz-seeds PRIVATE ferret_fuzz_session)

add_custom_target(ferret_fuzz DEPENDS ${FERRET_FUZZ_TARGETS} ferret-fuzz-seeds)
