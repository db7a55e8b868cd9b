<!-- ferret_ros_bridge against a running ferretd. Required: scene (the workspace's scene YAML).
     Remap the topics to the robot's drivers; every private parameter is in the README. -->
<launch>
  <arg name="server" default="127.0.0.1:50051"/>
  <arg name="scene"/>
  <arg name="planner" default=""/>
  <arg name="budget_seconds" default="0"/>
  <arg name="map_frame" default="map"/>
  <arg name="base_frame" default="base_link"/>
  <arg name="points" default="/head_camera/depth_registered/points"/>
  <!-- set to take the depth image instead of the cloud (e.g. Fetch's
       /head_camera/depth_registered/image_raw, 16UC1): a sixth of the bytes on the wire -->
  <arg name="depth" default=""/>
  <arg name="image" default="/head_camera/rgb/image_raw"/>
  <arg name="camera_info" default="/head_camera/rgb/camera_info"/>
  <arg name="joint_states" default="/joint_states"/>

  <node pkg="ferret_ros" type="ferret_ros_bridge" name="ferret_ros_bridge" output="screen">
    <param name="server" value="$(arg server)"/>
    <param name="scene" value="$(arg scene)"/>
    <param name="planner" value="$(arg planner)"/>
    <param name="budget_seconds" value="$(arg budget_seconds)"/>
    <param name="map_frame" value="$(arg map_frame)"/>
    <param name="base_frame" value="$(arg base_frame)"/>
    <param name="cloud_topic" value="$(arg points)"/>
    <param name="depth_topic" value="$(arg depth)"/>
    <param name="image_topic" value="$(arg image)"/>
    <param name="camera_info_topic" value="$(arg camera_info)"/>
    <param name="joint_states_topic" value="$(arg joint_states)"/>
  </node>
</launch>
