# ferret_perception: point clouds and images to object measurements (Algorithm 7 of the GPOMCP
# appendix). Depends on PCL, OpenCV and Eigen; never on gRPC or protobuf.
add_library(ferret_perception STATIC
  point_cloud.cc
  pcl_bridge.cc
)
add_library(ferret::perception ALIAS ferret_perception)
ferret_target_defaults(ferret_perception)
target_include_directories(ferret_perception PUBLIC ${PROJECT_SOURCE_DIR})
# PCL's and OpenCV's headers stay PRIVATE: only pcl_bridge.h exposes PCL types, and it is meant
# for this library's own translation units.
target_include_directories(ferret_perception SYSTEM PRIVATE ${PCL_INCLUDE_DIRS}
                           ${OpenCV_INCLUDE_DIRS})
target_link_libraries(ferret_perception
  PUBLIC Eigen3::Eigen absl::status absl::statusor
  PRIVATE fmt::fmt ${PCL_LIBRARIES} ${OpenCV_LIBS})
target_compile_definitions(ferret_perception PRIVATE ${PCL_DEFINITIONS})
