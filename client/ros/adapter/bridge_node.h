// BridgeNode: the ROS side of ferret_ros_bridge. It subscribes to the robot's frames (an
// organized PointCloud2 or a depth image, the colour image, CameraInfo; time-synchronised),
// its joint states and the executive's ActionDone reports; serves the actionlib action
// find_object (ferret_msgs/FindObjectAction); and publishes each planned action
// (ferret_msgs/PlannedAction) and the belief as RViz markers. The ferret side is
// client/ros/core's SearchBridge.
//
// One goal at a time. For each step the node takes the first frame stamped at or after the
// last ActionDone (the first frame after the goal was accepted, for the first step), looks up
// the camera in the base frame and the base in the map frame in tf at that frame's stamp, and
// the head and lift in the last joint state stamped at or before it (waiting, as for tf, until
// one stamped at or after it has come: a driver's joint states arrive on their own topic,
// before or after the frame), steps ferretd, publishes the action and waits for its ActionDone. A
// frame that cannot be used (no transform at its stamp, a malformed cloud, a frame ferretd refuses)
// is skipped for the next; ~max_frame_failures of them in a row, a step that fails otherwise
// (ferretd unreachable after the reconnects) or an executive that does not answer abort the goal
// with the reason.
#pragma once

#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>

#include <actionlib/server/simple_action_server.h>
#include <ferret_msgs/ActionDone.h>
#include <ferret_msgs/FindObjectAction.h>
#include <message_filters/subscriber.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "client/ros/core/search_bridge.h"

namespace ferret::client::ros_bridge {

struct BridgeNodeOptions {
  std::string map_frame = "map";
  std::string base_frame = "base_link";
  std::string camera_frame;            // "" = the cloud's (or depth image's) header.frame_id
  std::string cloud_topic = "points";  // sensor_msgs/PointCloud2, organized
  std::string depth_topic;             // instead of the cloud when set (16UC1 mm or 32FC1 m)
  std::string image_topic = "image";   // "" = no colour (geometry-only detection)
  std::string camera_info_topic = "camera_info";
  std::string joint_states_topic = "joint_states";  // "" = report the last commanded joints
  std::string head_pan_joint = "head_pan_joint";
  std::string head_tilt_joint = "head_tilt_joint";
  std::string lift_joint = "torso_lift_joint";
  double sync_slop_seconds = 0.05;  // ApproximateTime's largest stamp spread in a frame
  int frame_buffer = 16;            // frames kept while a step plans
  double frame_timeout_seconds = 30;
  double action_timeout_seconds = 300;  // waiting for the executive's ActionDone
  double tf_timeout_seconds = 1;
  // Frames in a row that cannot be used (a conversion or tf error, or refused by ferretd as
  // INVALID_ARGUMENT) before the goal is aborted with the last reason; each is logged.
  int max_frame_failures = 3;
  double marker_min_probability = 1e-3;  // guess cells drawn at or above this P(target)

  // INVALID_ARGUMENT naming the parameter: frame_buffer or max_frame_failures below 1, a
  // timeout not above 0 (tf's may be 0), a negative slop.
  absl::Status Validate() const;
};

class BridgeNode {
 public:
  BridgeNode(const ros::NodeHandle& nh, const BridgeNodeOptions& options,
             std::unique_ptr<SearchBridge> bridge);
  ~BridgeNode();

 private:
  struct Frame {
    sensor_msgs::PointCloud2ConstPtr cloud;
    sensor_msgs::ImageConstPtr depth;
    sensor_msgs::ImageConstPtr image;
    sensor_msgs::CameraInfoConstPtr info;
    ros::Time stamp;
    ros::WallTime received;
  };
  template <typename Primary>
  void Subscribe(message_filters::Subscriber<Primary>& primary);
  template <typename Primary>
  void OnSynced(const boost::shared_ptr<const Primary>& primary,
                const sensor_msgs::ImageConstPtr& image,
                const sensor_msgs::CameraInfoConstPtr& info);
  void OnFrame(Frame frame);
  void OnDone(const ferret_msgs::ActionDoneConstPtr& done);
  void OnJoints(const sensor_msgs::JointStateConstPtr& joints);
  void Execute(const ferret_msgs::FindObjectGoalConstPtr& goal);
  // Blocks for the first frame at or after `after` (any frame when `after` is zero); false on
  // preemption or timeout (*why says which).
  bool WaitFrame(const ros::Time& after, Frame* frame, std::string* why);
  bool WaitDone(std::uint64_t action_id, ferret_msgs::ActionDone* done, std::string* why);
  std::string Capture(const Frame& frame, SensorCapture* capture);
  // Joint states received up to `stamp` are complete: none came yet (the initial or commanded
  // joints are all there is), the newest is unstamped, or it is stamped at or after `stamp`.
  bool JointsReachLocked(const ros::Time& stamp) const;
  // The joints of the newest joint state stamped at or before `stamp` (the oldest kept when
  // all are later; the initial or commanded joints when none came).
  Joints JointsAtLocked(const ros::Time& stamp) const;
  void Finish(std::uint8_t status, const std::string& message, const PlannedStep* last);

  ros::NodeHandle nh_;
  BridgeNodeOptions options_;
  std::unique_ptr<SearchBridge> bridge_;
  tf2_ros::Buffer tf_;
  tf2_ros::TransformListener tf_listener_;
  ros::Publisher action_pub_, marker_pub_;
  ros::Subscriber done_sub_, joints_sub_;
  message_filters::Subscriber<sensor_msgs::PointCloud2> cloud_sub_;
  message_filters::Subscriber<sensor_msgs::Image> depth_sub_, image_sub_;
  message_filters::Subscriber<sensor_msgs::CameraInfo> info_sub_;
  std::shared_ptr<void> sync_;  // the message_filters synchronizer of the configured inputs

  std::mutex mu_;
  std::condition_variable cv_;
  bool active_ = false;  // a goal is being served: frames are kept
  std::deque<Frame> frames_;
  std::deque<ferret_msgs::ActionDone> dones_;
  Joints joints_;
  struct StampedJoints {
    ros::Time stamp;
    Joints joints;
  };
  std::deque<StampedJoints> joint_history_;  // the last kJointHistory read, oldest first
  static constexpr std::size_t kJointHistory = 256;

  actionlib::SimpleActionServer<ferret_msgs::FindObjectAction> server_;
};

}  // namespace ferret::client::ros_bridge
