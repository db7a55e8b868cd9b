<?xml version="1.0"?>
<!-- The ROS package the build assembles in build/<preset>/client/ros/package/ferret_ros: this
     file, launch/ and links to the built nodes, so that roslaunch and rosrun find them with
     ROS_PACKAGE_PATH pointing there. -->
<package format="2">
  <name>ferret_ros</name>
  <version>0.1.0</version>
  <description>ferret's ROS 1 bridge: find an object with ferretd from a robot's topics.</description>
  <maintainer email="ferret@localhost">ferret</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>catkin</buildtool_depend>
  <depend>roscpp</depend>
  <depend>actionlib</depend>
  <depend>tf2_ros</depend>
  <depend>message_filters</depend>
  <depend>cv_bridge</depend>
  <depend>sensor_msgs</depend>
  <depend>visualization_msgs</depend>
</package>
