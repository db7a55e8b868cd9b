#include "client/ros/adapter/bridge_node.h"

#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/synchronizer.h>
#include <visualization_msgs/MarkerArray.h>
#include <boost/bind/bind.hpp>

#include "client/ros/adapter/belief_markers.h"
#include "client/ros/adapter/ros_convert.h"

namespace ferret::client::ros_bridge {
namespace {

using message_filters::sync_policies::ApproximateTime;
using sensor_msgs::CameraInfo;
using sensor_msgs::Image;
using sensor_msgs::PointCloud2;

void SetPrimary(const sensor_msgs::PointCloud2ConstPtr& cloud, sensor_msgs::PointCloud2ConstPtr* c,
                sensor_msgs::ImageConstPtr* /*depth*/) {
  *c = cloud;
}
void SetPrimary(const sensor_msgs::ImageConstPtr& depth, sensor_msgs::PointCloud2ConstPtr* /*c*/,
                sensor_msgs::ImageConstPtr* d) {
  *d = depth;
}

ExecutionOutcome FromDone(std::uint8_t outcome) {
  switch (outcome) {
    case ferret_msgs::ActionDone::SUCCEEDED:
      return ExecutionOutcome::kSucceeded;
    case ferret_msgs::ActionDone::FAILED:
      return ExecutionOutcome::kFailed;
    default:
      return ExecutionOutcome::kNotExecuted;
  }
}

}  // namespace

absl::Status BridgeNodeOptions::Validate() const {
  auto bad = [](const std::string& name, double value, const char* rule) {
    return absl::InvalidArgumentError("~" + name + " = " + std::to_string(value) + ": " + rule);
  };
  if (frame_buffer < 1) return bad("frame_buffer", frame_buffer, "must be >= 1");
  if (max_frame_failures < 1) return bad("max_frame_failures", max_frame_failures, "must be >= 1");
  if (!(sync_slop_seconds >= 0)) return bad("sync_slop_seconds", sync_slop_seconds, "must be >= 0");
  if (!(frame_timeout_seconds > 0)) {
    return bad("frame_timeout_seconds", frame_timeout_seconds, "must be > 0");
  }
  if (!(action_timeout_seconds > 0)) {
    return bad("action_timeout_seconds", action_timeout_seconds, "must be > 0");
  }
  if (!(tf_timeout_seconds >= 0))
    return bad("tf_timeout_seconds", tf_timeout_seconds, "must be >= 0");
  return absl::OkStatus();
}

BridgeNode::BridgeNode(const ros::NodeHandle& nh, const BridgeNodeOptions& options,
                       std::unique_ptr<SearchBridge> bridge)
    : nh_(nh),
      options_(options),
      bridge_(std::move(bridge)),
      tf_(ros::Duration(120)),
      tf_listener_(tf_),
      server_(nh_, "find_object", boost::bind(&BridgeNode::Execute, this, boost::placeholders::_1),
              false) {
  joints_ = bridge_->initial_joints();
  action_pub_ = nh_.advertise<ferret_msgs::PlannedAction>("planned_action", 10);
  marker_pub_ = nh_.advertise<visualization_msgs::MarkerArray>("markers", 2, /*latch=*/true);
  done_sub_ = nh_.subscribe("action_done", 10, &BridgeNode::OnDone, this);
  if (!options_.joint_states_topic.empty()) {
    joints_sub_ = nh_.subscribe(options_.joint_states_topic, 10, &BridgeNode::OnJoints, this);
  }
  info_sub_.subscribe(nh_, options_.camera_info_topic, 5);
  if (!options_.image_topic.empty()) image_sub_.subscribe(nh_, options_.image_topic, 5);
  if (options_.depth_topic.empty()) {
    cloud_sub_.subscribe(nh_, options_.cloud_topic, 5);
    Subscribe(cloud_sub_);
  } else {
    depth_sub_.subscribe(nh_, options_.depth_topic, 5);
    Subscribe(depth_sub_);
  }
  server_.start();
}

BridgeNode::~BridgeNode() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    active_ = false;
  }
  cv_.notify_all();
  server_.shutdown();
}

template <typename Primary>
void BridgeNode::Subscribe(message_filters::Subscriber<Primary>& primary) {
  using boost::placeholders::_1;
  using boost::placeholders::_2;
  using boost::placeholders::_3;
  if (options_.image_topic.empty()) {
    using Policy = ApproximateTime<Primary, CameraInfo>;
    auto sync =
        std::make_shared<message_filters::Synchronizer<Policy>>(Policy(10), primary, info_sub_);
    sync->setMaxIntervalDuration(ros::Duration(options_.sync_slop_seconds));
    sync->registerCallback(
        boost::bind(&BridgeNode::OnSynced<Primary>, this, _1, sensor_msgs::ImageConstPtr(), _2));
    sync_ = sync;
  } else {
    using Policy = ApproximateTime<Primary, Image, CameraInfo>;
    auto sync = std::make_shared<message_filters::Synchronizer<Policy>>(Policy(10), primary,
                                                                        image_sub_, info_sub_);
    sync->setMaxIntervalDuration(ros::Duration(options_.sync_slop_seconds));
    sync->registerCallback(boost::bind(&BridgeNode::OnSynced<Primary>, this, _1, _2, _3));
    sync_ = sync;
  }
}

template <typename Primary>
void BridgeNode::OnSynced(const boost::shared_ptr<const Primary>& primary,
                          const sensor_msgs::ImageConstPtr& image,
                          const sensor_msgs::CameraInfoConstPtr& info) {
  Frame f;
  SetPrimary(primary, &f.cloud, &f.depth);
  f.image = image;
  f.info = info;
  f.stamp = primary->header.stamp;
  OnFrame(std::move(f));
}

void BridgeNode::OnFrame(Frame frame) {
  frame.received = ros::WallTime::now();
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!active_) return;  // no goal: nothing waits for frames
    frames_.push_back(std::move(frame));
    while (static_cast<int>(frames_.size()) > options_.frame_buffer) frames_.pop_front();
  }
  cv_.notify_all();
}

void BridgeNode::OnDone(const ferret_msgs::ActionDoneConstPtr& done) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!active_) return;
    dones_.push_back(*done);
    while (dones_.size() > 16) dones_.pop_front();
  }
  cv_.notify_all();
}

void BridgeNode::OnJoints(const sensor_msgs::JointStateConstPtr& joints) {
  std::lock_guard<std::mutex> lock(mu_);
  // Only a message with every configured joint (drivers often publish arms and heads apart).
  Joints read = joints_;
  if (ReadJoints(*joints, options_.head_pan_joint, options_.head_tilt_joint, options_.lift_joint,
                 &read)) {
    joints_ = read;
    joint_history_.push_back({joints->header.stamp, read});
    if (joint_history_.size() > kJointHistory) joint_history_.pop_front();
  }
}

bool BridgeNode::JointsReachLocked(const ros::Time& stamp) const {
  if (joint_history_.empty()) return true;
  const ros::Time& newest = joint_history_.back().stamp;
  return newest.isZero() || newest >= stamp;
}

Joints BridgeNode::JointsAtLocked(const ros::Time& stamp) const {
  if (joint_history_.empty()) return joints_;
  for (auto it = joint_history_.rbegin(); it != joint_history_.rend(); ++it) {
    if (it->stamp <= stamp) return it->joints;
  }
  return joint_history_.front().joints;
}

bool BridgeNode::WaitFrame(const ros::Time& after, Frame* frame, std::string* why) {
  std::unique_lock<std::mutex> lock(mu_);
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration<double>(options_.frame_timeout_seconds);
  while (true) {
    while (!frames_.empty() && !after.isZero() && frames_.front().stamp < after) {
      frames_.pop_front();
    }
    if (!frames_.empty()) {
      *frame = frames_.front();
      frames_.pop_front();
      return true;
    }
    if (server_.isPreemptRequested() || !ros::ok()) {
      *why = "preempted";
      return false;
    }
    cv_.wait_for(lock, std::chrono::milliseconds(100));
    if (std::chrono::steady_clock::now() >= deadline) {
      *why = "no frame within " + std::to_string(options_.frame_timeout_seconds) + " s on " +
             (options_.depth_topic.empty() ? options_.cloud_topic : options_.depth_topic);
      return false;
    }
  }
}

bool BridgeNode::WaitDone(std::uint64_t action_id, ferret_msgs::ActionDone* done,
                          std::string* why) {
  std::unique_lock<std::mutex> lock(mu_);
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration<double>(options_.action_timeout_seconds);
  while (true) {
    while (!dones_.empty()) {
      const ferret_msgs::ActionDone d = dones_.front();
      dones_.pop_front();
      if (d.action_id == action_id) {
        *done = d;
        return true;
      }
      ROS_WARN("ferret: ActionDone for action %llu while waiting for %llu: ignored",
               static_cast<unsigned long long>(d.action_id),
               static_cast<unsigned long long>(action_id));
    }
    if (server_.isPreemptRequested() || !ros::ok()) {
      *why = "preempted";
      return false;
    }
    cv_.wait_for(lock, std::chrono::milliseconds(100));
    if (std::chrono::steady_clock::now() >= deadline) {
      *why = "no ActionDone for action " + std::to_string(action_id) + " within " +
             std::to_string(options_.action_timeout_seconds) + " s";
      return false;
    }
  }
}

std::string BridgeNode::Capture(const Frame& f, SensorCapture* c) {
  const std::string camera_frame = !options_.camera_frame.empty() ? options_.camera_frame
                                   : f.cloud                      ? f.cloud->header.frame_id
                                                                  : f.depth->header.frame_id;
  const CameraModel camera = ReadCameraInfo(*f.info);
  std::string error = f.cloud ? ReadCloud(*f.cloud, c) : ReadDepth(*f.depth, camera, c);
  if (!f.image) c->bgr.clear();
  if (error.empty() && f.image) error = ReadColour(*f.image, c);
  if (!error.empty()) return error;
  c->camera = camera;
  // tf2's own wait polls every 10 ms; the transforms and joint states of a frame usually
  // arrive with it, so poll finely instead.
  const auto joints_reach = [&] {
    std::lock_guard<std::mutex> lock(mu_);
    return JointsReachLocked(f.stamp);
  };
  const ros::WallTime deadline =
      ros::WallTime::now() + ros::WallDuration(options_.tf_timeout_seconds);
  while (!(tf_.canTransform(options_.base_frame, camera_frame, f.stamp) &&
           tf_.canTransform(options_.map_frame, options_.base_frame, f.stamp) && joints_reach()) &&
         ros::WallTime::now() < deadline) {
    ros::WallDuration(0.0005).sleep();
  }
  try {
    c->camera_in_base =
        ToPose3(tf_.lookupTransform(options_.base_frame, camera_frame, f.stamp).transform);
    c->base_in_map =
        ToPose2(tf_.lookupTransform(options_.map_frame, options_.base_frame, f.stamp).transform);
  } catch (const tf2::TransformException& e) {
    return std::string("tf: ") + e.what();
  }
  c->stamp = f.stamp.toSec();
  std::lock_guard<std::mutex> lock(mu_);
  const Joints joints = JointsAtLocked(f.stamp);
  c->head_pan = joints.head_pan;
  c->head_tilt = joints.head_tilt;
  c->lift_height = joints.lift_height;
  return "";
}

void BridgeNode::Finish(std::uint8_t status, const std::string& message, const PlannedStep* last) {
  ferret_msgs::FindObjectResult result;
  result.status = status;
  result.message = message;
  result.session_id = bridge_->session_id();
  result.steps = bridge_->steps();
  if (last != nullptr && last->kind == ActionKind::kDeclareTarget) {
    result.object_id = last->object_id;
    result.box = ToMessage(last->box);
    result.probability = last->probability;
  }
  if (absl::Status s = bridge_->Close(); !s.ok()) {
    ROS_WARN("ferret: closing session %s: %s", result.session_id.c_str(),
             std::string(s.message()).c_str());
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    active_ = false;
    frames_.clear();
    dones_.clear();
  }
  ROS_INFO("ferret: search %s ended after %u steps: %s", result.session_id.c_str(), result.steps,
           message.c_str());
  if (status == ferret_msgs::FindObjectResult::PREEMPTED) {
    server_.setPreempted(result, message);
  } else if (status == ferret_msgs::FindObjectResult::FAILED) {
    server_.setAborted(result, message);
  } else {
    server_.setSucceeded(result, message);
  }
}

void BridgeNode::Execute(const ferret_msgs::FindObjectGoalConstPtr& goal) {
  using Result = ferret_msgs::FindObjectResult;
  SearchGoal search;
  for (const sensor_msgs::CompressedImage& image : goal->target_images) {
    search.target_images.emplace_back(image.data.begin(), image.data.end());
  }
  search.target_class = goal->target_class;
  {
    std::lock_guard<std::mutex> lock(mu_);
    active_ = true;
    frames_.clear();
    dones_.clear();
  }
  if (absl::Status s = bridge_->Start(search); !s.ok()) {
    Finish(Result::FAILED, "CreateSession: " + std::string(s.message()), nullptr);
    return;
  }
  ROS_INFO("ferret: search %s started; frames go to ferretd as %s from %s",
           bridge_->session_id().c_str(),
           options_.depth_topic.empty() ? "clouds" : "the depth images",
           (options_.depth_topic.empty() ? options_.cloud_topic : options_.depth_topic).c_str());
  ros::Time after;                             // zero: the first frame after the goal
  ros::WallTime ready = ros::WallTime::now();  // since when a frame could be taken
  std::uint64_t last_action_id = 0;
  ExecutionOutcome last_outcome = ExecutionOutcome::kNone;
  // One capture for the whole search: its buffers keep their capacity from frame to frame
  // (fresh 4 MB buffers cost ~10 ms of page faults per frame).
  SensorCapture capture;
  int failures = 0;  // unusable frames in a row
  while (true) {
    Frame frame;
    std::string why;
    if (!WaitFrame(after, &frame, &why)) {
      Finish(why == "preempted" ? Result::PREEMPTED : Result::FAILED, why, nullptr);
      return;
    }
    // A frame that cannot be used (conversion, tf, or refused by ferretd: nothing changed
    // there) is skipped for the next one, up to ~max_frame_failures in a row.
    const auto skip = [&](const std::string& why_skipped) {
      if (++failures >= options_.max_frame_failures) {
        Finish(Result::FAILED, why_skipped, nullptr);
        return false;
      }
      ROS_WARN("ferret: frame at %.3f skipped (%d of %d in a row): %s", frame.stamp.toSec(),
               failures, options_.max_frame_failures, why_skipped.c_str());
      return true;
    };
    if (std::string error = Capture(frame, &capture); !error.empty()) {
      if (skip(error)) continue;
      return;
    }
    capture.last_action_id = last_action_id;
    capture.last_outcome = last_outcome;
    const ros::WallTime sent = ros::WallTime::now();
    absl::StatusOr<PlannedStep> step = bridge_->Step(capture);
    const ros::WallTime answered = ros::WallTime::now();
    if (absl::IsInvalidArgument(step.status())) {
      if (skip("ferretd refused the frame: " + std::string(step.status().message()))) continue;
      return;
    }
    if (!step.ok()) {
      Finish(Result::FAILED, "Step: " + std::string(step.status().message()), nullptr);
      return;
    }
    failures = 0;
    action_pub_.publish(ToMessage(*step, options_.map_frame, ros::Time::now()));
    const ros::WallTime published = ros::WallTime::now();

    ferret_msgs::FindObjectFeedback feedback;
    feedback.step = bridge_->steps();
    feedback.action = step->name;
    feedback.best_object_id = step->best_object_id;
    feedback.best_target_probability = step->best_target_probability;
    feedback.objects = step->objects;
    feedback.step_seconds = (answered - sent).toSec();
    feedback.server_seconds = step->server_seconds;
    // From the moment the step could start (the frame in hand and the last action reported)
    // to the action published.
    feedback.latency_seconds = (published - std::max(frame.received, ready)).toSec();
    feedback.bridge_seconds = feedback.latency_seconds - feedback.step_seconds;
    server_.publishFeedback(feedback);
    ROS_DEBUG("ferret: step %u %s (round trip %.3f s, server %.3f s, bridge %.4f s)", feedback.step,
              step->name.c_str(), feedback.step_seconds, feedback.server_seconds,
              feedback.bridge_seconds);

    if (marker_pub_.getNumSubscribers() > 0) {
      absl::StatusOr<BeliefView> belief = bridge_->Belief(options_.marker_min_probability);
      if (belief.ok()) {
        if (step->kind == ActionKind::kDeclareTarget) belief->declared_object_id = step->object_id;
        marker_pub_.publish(BeliefMarkers(*belief, options_.map_frame, ros::Time::now()));
      } else {
        ROS_WARN("ferret: GetBelief: %s", std::string(belief.status().message()).c_str());
      }
    }
    if (step->kind == ActionKind::kDeclareTarget) {
      Finish(Result::FOUND, "declared " + step->name.substr(std::string("declare ").size()),
             &*step);
      return;
    }
    if (step->done || step->kind == ActionKind::kNone) {
      Finish(Result::STOPPED, "the search ended without a declaration", &*step);
      return;
    }
    ferret_msgs::ActionDone done;
    if (!WaitDone(step->action_id, &done, &why)) {
      Finish(why == "preempted" ? Result::PREEMPTED : Result::FAILED, why, nullptr);
      return;
    }
    ready = ros::WallTime::now();
    after = done.header.stamp;
    last_action_id = done.action_id;
    last_outcome = FromDone(done.outcome);
    if (options_.joint_states_topic.empty() && last_outcome == ExecutionOutcome::kSucceeded) {
      std::lock_guard<std::mutex> lock(mu_);
      if (step->kind == ActionKind::kMoveHead) {
        joints_.head_pan = step->head_pan;
        joints_.head_tilt = step->head_tilt;
      }
      if (step->kind == ActionKind::kMoveLift) joints_.lift_height = step->lift_height;
    }
  }
}

}  // namespace ferret::client::ros_bridge
