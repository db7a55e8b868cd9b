cmake_minimum_required(VERSION 3.25)
# C is enabled on purpose: Debian's PCL config pulls VTK/MPI checks that fail without it.
project(ferret VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(FerretOptions)
include(FerretDependencies)

if(FERRET_BUILD_TESTS)
  enable_testing()
  include(GoogleTest)
endif()

add_subdirectory(proto)
add_subdirectory(world)
add_subdirectory(planner)
add_subdirectory(perception)
add_subdirectory(sim)
add_subdirectory(server)
add_subdirectory(client)
if(FERRET_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(FERRET_FUZZ)
  add_subdirectory(fuzz)
endif()

# The layering rules of ARCHITECTURE.md, checked on every configure: world/ below everything,
# planner/ and perception/ side by side on it, sim/ above both; none of them sees gRPC.
set(_ferret_no_grpc "([Gg][Rr][Pp][Cc]|[Pp]rotobuf)")
set(_ferret_grpc_why
    "Only server/ and client/ see gRPC or protobuf: convert between proto and domain types there.")
ferret_forbid_links(ferret_world "${_ferret_no_grpc}|^ferret_|^pcl_|^opencv_"
                    "world/ is the shared base: Eigen and abseil only. ${_ferret_grpc_why}")
ferret_forbid_links(ferret_planner "${_ferret_no_grpc}|^ferret_(perception|sim)$"
                    "planner/ stands on world/ alone. ${_ferret_grpc_why}")
ferret_forbid_links(ferret_perception "${_ferret_no_grpc}|^ferret_(planner|sim)$"
                    "perception/ stands on world/ alone. ${_ferret_grpc_why}")
ferret_forbid_links(ferret_sim "${_ferret_no_grpc}" "${_ferret_grpc_why}")
