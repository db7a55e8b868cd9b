// ferret_ros_bridge: a ROS 1 node between a robot and ferretd. Parameters (private, ~name)
// are listed in the README ("ROS"); the required one is ~scene (the workspace).
#include <cstdlib>
#include <string>

#include <ros/ros.h>

#include "client/ros/adapter/bridge_node.h"

namespace {

using ferret::client::ros_bridge::BridgeNode;
using ferret::client::ros_bridge::BridgeNodeOptions;
using ferret::client::ros_bridge::SearchBridge;
using ferret::client::ros_bridge::SearchBridgeOptions;

std::string Env(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::string(v) : fallback;
}

SearchBridgeOptions ReadBridgeOptions(const ros::NodeHandle& p) {
  SearchBridgeOptions o;
  p.param<std::string>("server", o.server, Env("FERRET_SERVER", o.server));
  p.param<std::string>("token", o.token, Env("FERRET_TOKEN", ""));
  p.param<std::string>("tls_ca", o.tls_ca, Env("FERRET_TLS_CA", ""));
  p.param<std::string>("scene", o.scene_file, "");
  p.param<std::string>("planner", o.planner, "");
  p.param("budget_seconds", o.budget_seconds, 0.0);
  int simulations = 0;
  p.param("budget_simulations", simulations, 0);
  o.budget_simulations = simulations > 0 ? static_cast<std::uint64_t>(simulations) : 0;
  int seed = 0;
  p.param("seed", seed, 0);
  o.seed = seed > 0 ? static_cast<std::uint64_t>(seed) : 0;
  p.param("step_timeout_seconds", o.step_timeout_seconds, 0.0);
  p.param("max_reconnects", o.max_reconnects, o.max_reconnects);
  o.labels["client"] = "ferret_ros_bridge";
  return o;
}

BridgeNodeOptions ReadNodeOptions(const ros::NodeHandle& p) {
  BridgeNodeOptions o;
  p.param("map_frame", o.map_frame, o.map_frame);
  p.param("base_frame", o.base_frame, o.base_frame);
  p.param("camera_frame", o.camera_frame, o.camera_frame);
  p.param("cloud_topic", o.cloud_topic, o.cloud_topic);
  p.param("depth_topic", o.depth_topic, o.depth_topic);
  p.param("image_topic", o.image_topic, o.image_topic);
  p.param("camera_info_topic", o.camera_info_topic, o.camera_info_topic);
  p.param("joint_states_topic", o.joint_states_topic, o.joint_states_topic);
  p.param("head_pan_joint", o.head_pan_joint, o.head_pan_joint);
  p.param("head_tilt_joint", o.head_tilt_joint, o.head_tilt_joint);
  p.param("lift_joint", o.lift_joint, o.lift_joint);
  p.param("sync_slop_seconds", o.sync_slop_seconds, o.sync_slop_seconds);
  p.param("frame_buffer", o.frame_buffer, o.frame_buffer);
  p.param("frame_timeout_seconds", o.frame_timeout_seconds, o.frame_timeout_seconds);
  p.param("action_timeout_seconds", o.action_timeout_seconds, o.action_timeout_seconds);
  p.param("tf_timeout_seconds", o.tf_timeout_seconds, o.tf_timeout_seconds);
  p.param("max_frame_failures", o.max_frame_failures, o.max_frame_failures);
  p.param("marker_min_probability", o.marker_min_probability, o.marker_min_probability);
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "ferret_ros_bridge");
  ros::NodeHandle nh;
  ros::NodeHandle p("~");
  const SearchBridgeOptions bridge_options = ReadBridgeOptions(p);
  const BridgeNodeOptions node_options = ReadNodeOptions(p);
  if (bridge_options.scene_file.empty()) {
    ROS_FATAL(
        "ferret_ros_bridge: ~scene is required: the scene YAML whose workspace, robot and "
        "target size the session takes (scenes/ has examples)");
    return 2;
  }
  if (absl::Status s = node_options.Validate(); !s.ok()) {
    ROS_FATAL("ferret_ros_bridge: %s", std::string(s.message()).c_str());
    return 2;
  }
  auto bridge = SearchBridge::Create(bridge_options);
  if (!bridge.ok()) {
    ROS_FATAL("ferret_ros_bridge: %s", std::string(bridge.status().message()).c_str());
    return 2;
  }
  ros::AsyncSpinner spinner(2);
  spinner.start();
  BridgeNode node(nh, node_options, *std::move(bridge));
  ROS_INFO("ferret_ros_bridge: serving find_object against %s", bridge_options.server.c_str());
  ros::waitForShutdown();
  return 0;
}
