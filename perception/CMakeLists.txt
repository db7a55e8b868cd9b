# ferret_perception: point clouds and images to object measurements (Algorithm 7 of the GPOMCP
# appendix). Depends on world/, PCL, OpenCV and Eigen; never on the planner, gRPC or protobuf.
add_library(ferret_perception STATIC
  association.cc
  cluster_split.cc
  euclidean_components.cc
  frame.cc
  fusion.cc
  image.cc
  moveability.cc
  object_box.cc
  pcd_io.cc
  pcl_bridge.cc
  pipeline.cc
  point_cloud.cc
  cloud_normalize.cc
  depth_image.cc
  real_scene.cc
  registration.cc
  segmentation.cc
  sift_detector.cc
  yolo_detector.cc
)
add_library(ferret::perception ALIAS ferret_perception)
ferret_target_defaults(ferret_perception)
target_include_directories(ferret_perception PUBLIC ${PROJECT_SOURCE_DIR})
# PCL's and OpenCV's headers stay PRIVATE: only pcl_bridge.h exposes PCL types, and it is meant
# for this library's own translation units.
target_include_directories(ferret_perception SYSTEM PRIVATE ${PCL_INCLUDE_DIRS}
                           ${OpenCV_INCLUDE_DIRS})
target_link_libraries(ferret_perception
  PUBLIC ferret_world Eigen3::Eigen absl::status absl::statusor absl::flat_hash_map
  PRIVATE fmt::fmt ${PCL_LIBRARIES} ${OpenCV_LIBS})
target_compile_definitions(ferret_perception PRIVATE ${PCL_DEFINITIONS})

# ferret-perfbench: latency and accuracy on rendered frames (the simulator's renderer) and on
# the real milk scene.
if(FERRET_BUILD_BENCHMARKS)
  add_executable(ferret-perfbench bench/perfbench_main.cc bench/real_scene_bench.cc)
  ferret_target_defaults(ferret-perfbench)
  target_compile_definitions(ferret-perfbench PRIVATE FERRET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(ferret-perfbench PRIVATE ferret_perception ferret_sim CLI11::CLI11
                        nlohmann_json::nlohmann_json)
endif()
