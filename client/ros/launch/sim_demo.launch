<!-- The bridge with the simulated robot of ferret_sim_robot instead of a robot: the demo and a
     way to try an integration without hardware. Send a goal with
     `ferret_find_object $(target_images_dir)/*.png` once the robot has written the images. -->
<launch>
  <arg name="server" default="127.0.0.1:50051"/>
  <arg name="scene"/>
  <arg name="world_seed" default="1"/>
  <arg name="target_images_dir" default="/tmp"/>
  <arg name="bag" default=""/>

  <node pkg="ferret_ros" type="ferret_sim_robot" name="ferret_sim_robot" output="screen">
    <param name="scene" value="$(arg scene)"/>
    <param name="world_seed" value="$(arg world_seed)"/>
    <param name="target_images_dir" value="$(arg target_images_dir)"/>
    <param name="bag" value="$(arg bag)"/>
  </node>
  <node pkg="ferret_ros" type="ferret_ros_bridge" name="ferret_ros_bridge" output="screen">
    <param name="server" value="$(arg server)"/>
    <param name="scene" value="$(arg scene)"/>
    <param name="cloud_topic" value="points"/>
    <param name="image_topic" value="image"/>
    <param name="camera_info_topic" value="camera_info"/>
  </node>
</launch>
