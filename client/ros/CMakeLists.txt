# client/ros: ferret for robots that run ROS 1. core/ is middleware-neutral C++20 (frames,
# planned actions, the belief to draw, the session); adapter/ is the ROS 1 side, compiled as
# C++17 because the ROS 1 message headers do not compile as C++20 (std::allocator<void>::
# rebind is gone), and linked to core/ without core's usage requirements. A ROS 2 port would
# be a second adapter/ on the same core/.

add_library(ferret_ros_core STATIC
  core/capture_convert.cc
  core/depth_points.cc
  core/search_bridge.cc
  core/sim_executive.cc
)
ferret_target_defaults(ferret_ros_core)
target_include_directories(ferret_ros_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ferret_ros_core PUBLIC ferret_client PRIVATE fmt::fmt)

option(FERRET_BUILD_ROS "Build the ROS 1 bridge (client/ros) when the ROS packages are found" ON)
if(NOT FERRET_BUILD_ROS)
  return()
endif()

pkg_check_modules(FERRET_ROS QUIET IMPORTED_TARGET
  roscpp actionlib tf2_ros message_filters cv_bridge sensor_msgs geometry_msgs std_msgs
  actionlib_msgs visualization_msgs tf2_msgs)
find_library(FERRET_ROSBAG_STORAGE rosbag_storage)
find_library(FERRET_ROS_CLASS_LOADER class_loader)
find_path(FERRET_ROS_PLUGINLIB_INCLUDE pluginlib/class_loader.hpp PATHS /usr/include/pluginlib)
find_path(FERRET_ROS_CLASS_LOADER_INCLUDE class_loader/class_loader.hpp
          PATHS /usr/include/class_loader)
find_path(FERRET_ROS_RCPPUTILS_INCLUDE rcpputils/shared_library.hpp PATHS /usr/include/rcpputils)
find_path(FERRET_ROS_RCUTILS_INCLUDE rcutils/types.h PATHS /usr/include/rcutils)
find_path(FERRET_ROS_AMENT_INDEX_INCLUDE ament_index_cpp/get_package_prefix.hpp
          PATHS /usr/include/ament_index_cpp)
find_program(FERRET_ROS_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
set(FERRET_GENCPP /usr/lib/gencpp/gen_cpp.py)
set(FERRET_GENACTION /usr/lib/actionlib_msgs/genaction.py)
set(FERRET_GENPY /usr/lib/genpy/genmsg_py.py)
set(_ros_missing "")
if(NOT FERRET_ROS_FOUND)
  list(APPEND _ros_missing "roscpp/actionlib/tf2_ros/message_filters/cv_bridge (pkg-config)")
endif()
foreach(_v FERRET_ROSBAG_STORAGE FERRET_ROS_CLASS_LOADER FERRET_ROS_PLUGINLIB_INCLUDE
           FERRET_ROS_CLASS_LOADER_INCLUDE FERRET_ROS_RCPPUTILS_INCLUDE FERRET_ROS_RCUTILS_INCLUDE
           FERRET_ROS_AMENT_INDEX_INCLUDE FERRET_ROS_PYTHON)
  if(NOT ${_v})
    list(APPEND _ros_missing ${_v})
  endif()
endforeach()
foreach(_f ${FERRET_GENCPP} ${FERRET_GENACTION} ${FERRET_GENPY} /usr/share/std_msgs/msg/Header.msg
           /usr/share/sensor_msgs/msg/CompressedImage.msg)
  if(NOT EXISTS ${_f})
    list(APPEND _ros_missing ${_f})
  endif()
endforeach()
if(_ros_missing)
  message(STATUS "ferret: ROS 1 bridge skipped, missing: ${_ros_missing} "
                 "(scripts/install-deps.sh installs them)")
  return()
endif()
message(STATUS "ferret: building the ROS 1 bridge (client/ros)")

# ferret_msgs: PlannedAction, ActionDone, ObjectBox and the FindObject action, generated with
# genaction, gencpp and genpy as catkin would, into the build tree.
set(_gen ${CMAKE_CURRENT_BINARY_DIR}/ferret_msgs)
set(_action_msgs Action ActionGoal ActionResult ActionFeedback Goal Result Feedback)
set(_action_outputs "")
foreach(_m ${_action_msgs})
  list(APPEND _action_outputs ${_gen}/msg/FindObject${_m}.msg)
endforeach()
add_custom_command(
  OUTPUT ${_action_outputs}
  COMMAND ${FERRET_ROS_PYTHON} ${FERRET_GENACTION}
          ${CMAKE_CURRENT_SOURCE_DIR}/action/FindObject.action -o ${_gen}/msg
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/action/FindObject.action
  COMMENT "genaction FindObject.action" VERBATIM)
set(_msg_files ${CMAKE_CURRENT_SOURCE_DIR}/msg/ObjectBox.msg
               ${CMAKE_CURRENT_SOURCE_DIR}/msg/PlannedAction.msg
               ${CMAKE_CURRENT_SOURCE_DIR}/msg/ActionDone.msg ${_action_outputs})
set(_search -Iferret_msgs:${CMAKE_CURRENT_SOURCE_DIR}/msg -Iferret_msgs:${_gen}/msg
            -Istd_msgs:/usr/share/std_msgs/msg -Igeometry_msgs:/usr/share/geometry_msgs/msg
            -Isensor_msgs:/usr/share/sensor_msgs/msg
            -Iactionlib_msgs:/usr/share/actionlib_msgs/msg)
set(_headers "")
foreach(_msg ${_msg_files})
  get_filename_component(_name ${_msg} NAME_WE)
  set(_header ${_gen}/include/ferret_msgs/${_name}.h)
  add_custom_command(
    OUTPUT ${_header}
    COMMAND ${FERRET_ROS_PYTHON} ${FERRET_GENCPP} ${_msg} -p ferret_msgs
            -o ${_gen}/include/ferret_msgs -e /usr/share/gencpp ${_search}
    DEPENDS ${_msg_files}
    COMMENT "gencpp ${_name}.msg" VERBATIM)
  list(APPEND _headers ${_header})
endforeach()
# The same messages for Python (genpy), importable with PYTHONPATH=build/<preset>/client/ros/python.
set(_py ${CMAKE_CURRENT_BINARY_DIR}/python/ferret_msgs)
set(_py_modules "")
foreach(_msg ${_msg_files})
  get_filename_component(_name ${_msg} NAME_WE)
  add_custom_command(
    OUTPUT ${_py}/msg/_${_name}.py
    COMMAND ${FERRET_ROS_PYTHON} ${FERRET_GENPY} ${_msg} -p ferret_msgs -o ${_py}/msg ${_search}
    DEPENDS ${_msg_files}
    COMMENT "genpy ${_name}.msg" VERBATIM)
  list(APPEND _py_modules ${_py}/msg/_${_name}.py)
endforeach()
add_custom_command(
  OUTPUT ${_py}/msg/__init__.py ${_py}/__init__.py
  COMMAND ${FERRET_ROS_PYTHON} ${FERRET_GENPY} --initpy -p ferret_msgs -o ${_py}/msg
  COMMAND ${CMAKE_COMMAND} -E touch ${_py}/__init__.py
  DEPENDS ${_py_modules}
  COMMENT "genpy ferret_msgs/__init__.py" VERBATIM)
add_custom_target(ferret_msgs_generate ALL DEPENDS ${_headers} ${_py}/msg/__init__.py)
add_library(ferret_msgs INTERFACE)
add_dependencies(ferret_msgs ferret_msgs_generate)
target_include_directories(ferret_msgs SYSTEM INTERFACE ${_gen}/include)

# Writing bags: Debian's librosbag-storage-dev ships no pkg-config file that resolves (it asks
# for a ROS 1 pluginlib.pc; the pluginlib it pulls in is ROS 2's), so its library and the
# include folders its bag.h reaches are found one by one above.

# The ROS side, C++17: conversions and markers in a library the nodes and its test share.
function(ferret_ros_target target)
  set_target_properties(${target} PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
  target_compile_options(${target} PRIVATE ${FERRET_WARNING_FLAGS})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_include_directories(${target} SYSTEM PRIVATE ${FERRET_ROS_INCLUDE_DIRS})
endfunction()

add_library(ferret_ros_adapter STATIC adapter/ros_convert.cc adapter/belief_markers.cc
                                      adapter/bridge_node.cc)
ferret_ros_target(ferret_ros_adapter)
target_link_libraries(ferret_ros_adapter PUBLIC ferret_msgs PkgConfig::FERRET_ROS $<LINK_ONLY:ferret_ros_core>)

add_executable(ferret_ros_bridge adapter/ferret_ros_bridge_main.cc)
ferret_ros_target(ferret_ros_bridge)
target_link_libraries(ferret_ros_bridge PRIVATE ferret_ros_adapter $<LINK_ONLY:ferret_ros_core>)

add_executable(ferret_sim_robot adapter/ferret_sim_robot_main.cc)
ferret_ros_target(ferret_sim_robot)
target_include_directories(ferret_sim_robot SYSTEM PRIVATE
  ${FERRET_ROS_PLUGINLIB_INCLUDE} ${FERRET_ROS_CLASS_LOADER_INCLUDE}
  ${FERRET_ROS_RCPPUTILS_INCLUDE} ${FERRET_ROS_RCUTILS_INCLUDE} ${FERRET_ROS_AMENT_INDEX_INCLUDE})
target_link_libraries(ferret_sim_robot PRIVATE ferret_ros_adapter $<LINK_ONLY:ferret_ros_core>
  ${FERRET_ROSBAG_STORAGE} ${FERRET_ROS_CLASS_LOADER})

add_executable(ferret_find_object adapter/ferret_find_object_main.cc)
ferret_ros_target(ferret_find_object)
target_link_libraries(ferret_find_object PRIVATE ferret_ros_adapter)

# The ROS package roslaunch and rosrun find (README "ROS"): package.xml, launch/ and links to
# the nodes in build/<preset>/client/ros/package/ferret_ros.
set(_package ${CMAKE_CURRENT_BINARY_DIR}/package/ferret_ros)
file(MAKE_DIRECTORY ${_package}/launch)
configure_file(package.xml ${_package}/package.xml COPYONLY)
foreach(_launch bridge.launch sim_demo.launch)
  configure_file(launch/${_launch} ${_package}/launch/${_launch} COPYONLY)
endforeach()
foreach(_node ferret_ros_bridge ferret_sim_robot ferret_find_object)
  add_custom_command(TARGET ${_node} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E create_symlink $<TARGET_FILE:${_node}> ${_package}/${_node}
    VERBATIM)
endforeach()

# The README's example executive, built so that it keeps compiling.
add_executable(ferret_ros_executive_example examples/executive_example.cc)
ferret_ros_target(ferret_ros_executive_example)
target_link_libraries(ferret_ros_executive_example PRIVATE ferret_ros_adapter)
