// ferret_sim_robot: a simulated robot and its executive as ROS 1 nodes see one. It renders
// what the camera sees in a scene of scenes/ (client/ros/core/sim_executive.h) and publishes
// it as a robot's drivers would: the organized cloud, its depth image (16UC1), the BGR8 image,
// CameraInfo, the camera in the base frame and the base in the map frame on /tf, the head and
// lift as JointState. It executes each ferret_msgs/PlannedAction in that world and reports
// ActionDone, then publishes the new view. While it waits for an action it republishes the current
// view (fresh stamps, same content) so that a bridge started later still gets a frame.
//
// Private parameters: ~scene (required), ~world_seed (1), ~map_frame (map), ~base_frame
// (base_link), ~camera_frame (head_camera_rgb_optical_frame), ~head_pan_joint,
// ~head_tilt_joint, ~lift_joint (as the bridge's), ~republish_seconds (1),
// ~joint_states_lag_seconds (0: a view's joint states are published before its frame; above 0,
// that long after it, as a driver whose joint topic lags its camera's), ~bag (a rosbag to
// write everything published and every action received into; "" none), ~target_images_dir
// (writes target_K.png, the reference images a goal carries; "" none), ~outcome_file (JSON of
// the episode's outcome and actions, written when it ends; "" none). Topics: points, depth,
// image, camera_info, joint_states, planned_action (in), action_done (out). Exits when the
// episode ends.
#include <deque>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>

#include <ferret_msgs/ActionDone.h>
#include <ferret_msgs/PlannedAction.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <tf2_msgs/TFMessage.h>

#include <nlohmann/json.hpp>

#include "client/ros/adapter/ros_convert.h"
#include "client/ros/core/sim_executive.h"

namespace {

using namespace ferret::client::ros_bridge;

class SimRobotNode {
 public:
  SimRobotNode(ros::NodeHandle nh, const ros::NodeHandle& p, std::unique_ptr<SimExecutive> exec)
      : nh_(nh), exec_(std::move(exec)) {
    p.param<std::string>("map_frame", map_frame_, "map");
    p.param<std::string>("base_frame", base_frame_, "base_link");
    p.param<std::string>("camera_frame", camera_frame_, "head_camera_rgb_optical_frame");
    p.param<std::string>("head_pan_joint", pan_joint_, "head_pan_joint");
    p.param<std::string>("head_tilt_joint", tilt_joint_, "head_tilt_joint");
    p.param<std::string>("lift_joint", lift_joint_, "torso_lift_joint");
    p.param<std::string>("outcome_file", outcome_file_, "");
    double republish = 1.0;
    p.param("republish_seconds", republish, republish);
    p.param("joint_states_lag_seconds", joints_lag_, 0.0);
    std::string bag, images_dir;
    p.param<std::string>("bag", bag, "");
    p.param<std::string>("target_images_dir", images_dir, "");
    if (!images_dir.empty()) WriteTargetImages(images_dir);
    if (!bag.empty()) {
      bag_ = std::make_unique<rosbag::Bag>(bag, rosbag::bagmode::Write);
    }
    tf_pub_ = nh.advertise<tf2_msgs::TFMessage>("/tf", 10);
    joints_pub_ = nh.advertise<sensor_msgs::JointState>("joint_states", 10);
    cloud_pub_ = nh.advertise<sensor_msgs::PointCloud2>("points", 2);
    depth_pub_ = nh.advertise<sensor_msgs::Image>("depth", 2);
    image_pub_ = nh.advertise<sensor_msgs::Image>("image", 2);
    info_pub_ = nh.advertise<sensor_msgs::CameraInfo>("camera_info", 2);
    done_pub_ = nh.advertise<ferret_msgs::ActionDone>("action_done", 10);
    action_sub_ = nh.subscribe("planned_action", 10, &SimRobotNode::OnAction, this);
    capture_ = exec_->Capture();
    timer_ = nh.createTimer(ros::Duration(republish), [this](const ros::TimerEvent&) {
      std::lock_guard<std::mutex> lock(mu_);
      if (!ended_) Publish();
    });
  }

  ~SimRobotNode() {
    if (bag_) bag_->close();
  }

 private:
  template <typename M>
  void Send(ros::Publisher& pub, const M& message) {
    pub.publish(message);
    if (bag_) bag_->write(pub.getTopic(), ros::Time::now(), message);
  }

  void Publish() {
    const ros::Time now = ros::Time::now();
    tf2_msgs::TFMessage tf;
    tf.transforms.push_back(
        ToTransformMessage(PlanarPose3(capture_.base_in_map), map_frame_, base_frame_, now));
    tf.transforms.push_back(
        ToTransformMessage(capture_.camera_in_base, base_frame_, camera_frame_, now));
    Send(tf_pub_, tf);
    const sensor_msgs::JointState joints =
        ToJointStateMessage(capture_, pan_joint_, tilt_joint_, lift_joint_, now);
    if (joints_lag_ <= 0.0) Send(joints_pub_, joints);
    Send(image_pub_, ToImageMessage(capture_, camera_frame_, now));
    Send(info_pub_, ToCameraInfoMessage(capture_, camera_frame_, now));
    Send(depth_pub_, ToDepthMessage(capture_, camera_frame_, now));
    Send(cloud_pub_, ToCloudMessage(capture_, camera_frame_, now));
    if (joints_lag_ > 0.0) {
      // One-shot timers, kept until they fire (a few per step).
      while (lagged_.size() > 8) lagged_.pop_front();
      lagged_.push_back(nh_.createTimer(
          ros::Duration(joints_lag_),
          [this, joints](const ros::TimerEvent&) {
            std::lock_guard<std::mutex> lock(mu_);
            if (!ended_) Send(joints_pub_, joints);
          },
          /*oneshot=*/true));
    }
  }

  void OnAction(const ferret_msgs::PlannedActionConstPtr& action) {
    std::lock_guard<std::mutex> lock(mu_);
    if (ended_ || action->action_id == last_action_id_) return;  // a repeat
    if (bag_) bag_->write(action_sub_.getTopic(), ros::Time::now(), *action);
    last_action_id_ = action->action_id;
    const bool more = exec_->Execute(FromMessage(*action));
    ferret_msgs::ActionDone done;
    done.header.stamp = ros::Time::now();
    done.action_id = action->action_id;
    if (more) {
      capture_ = exec_->Capture();
      done.outcome = static_cast<std::uint8_t>(capture_.last_outcome);
    } else {
      done.outcome = ferret_msgs::ActionDone::SUCCEEDED;
    }
    Send(done_pub_, done);
    ROS_INFO("ferret_sim_robot: executed %s", action->name.c_str());
    if (!more) {
      End();
      return;
    }
    Publish();
  }

  void End() {
    ended_ = true;
    ROS_INFO("ferret_sim_robot: %s after %d steps", exec_->outcome().c_str(), exec_->steps());
    if (!outcome_file_.empty()) {
      const nlohmann::json outcome = {{"scene", exec_->scene_name()},
                                      {"outcome", exec_->outcome()},
                                      {"steps", exec_->steps()},
                                      {"actions", exec_->actions()}};
      std::ofstream(outcome_file_) << outcome.dump() << "\n";
    }
    if (bag_) bag_->close();
    bag_.reset();
    ros::shutdown();
  }

  void WriteTargetImages(const std::string& dir) {
    const std::vector<std::string> images = exec_->TargetImages();
    for (std::size_t i = 0; i < images.size(); ++i) {
      std::ofstream(dir + "/target_" + std::to_string(i) + ".png", std::ios::binary) << images[i];
    }
  }

  ros::NodeHandle nh_;
  std::unique_ptr<SimExecutive> exec_;
  std::mutex mu_;
  double joints_lag_ = 0.0;
  std::deque<ros::Timer> lagged_;  // joint states to publish after their frame
  SensorCapture capture_;
  std::uint64_t last_action_id_ = 0;
  bool ended_ = false;
  std::string map_frame_, base_frame_, camera_frame_, pan_joint_, tilt_joint_, lift_joint_;
  std::string outcome_file_;
  std::unique_ptr<rosbag::Bag> bag_;
  ros::Publisher tf_pub_, joints_pub_, cloud_pub_, depth_pub_, image_pub_, info_pub_, done_pub_;
  ros::Subscriber action_sub_;
  ros::Timer timer_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "ferret_sim_robot");
  ros::NodeHandle nh;
  ros::NodeHandle p("~");
  SimExecutiveOptions options;
  p.param<std::string>("scene", options.scene_file, "");
  int seed = 1;
  p.param("world_seed", seed, seed);
  options.world_seed = static_cast<std::uint64_t>(seed);
  if (options.scene_file.empty()) {
    ROS_FATAL("ferret_sim_robot: ~scene is required (a scene YAML of scenes/)");
    return 2;
  }
  auto exec = SimExecutive::Create(options);
  if (!exec.ok()) {
    ROS_FATAL("ferret_sim_robot: %s", std::string(exec.status().message()).c_str());
    return 2;
  }
  SimRobotNode node(nh, p, *std::move(exec));
  ros::spin();
  return 0;
}
