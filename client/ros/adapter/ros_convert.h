// ROS 1 messages to and from the middleware-neutral values of client/ros/core/bridge_types.h:
// the bridge node reads a robot's PointCloud2 (or depth image), colour image, CameraInfo, tf
// and JointState into a SensorCapture and publishes each PlannedStep as a
// ferret_msgs/PlannedAction; the simulated robot node does the reverse. Functions only, no
// node handle: testable without a master. Errors come back as a message ("" when fine).
#pragma once

#include <cstddef>
#include <string>

#include <ferret_msgs/ObjectBox.h>
#include <ferret_msgs/PlannedAction.h>
#include <geometry_msgs/Pose.h>
#include <geometry_msgs/TransformStamped.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/PointCloud2.h>

#include "client/ros/core/bridge_types.h"

namespace ferret::client::ros_bridge {

// The most points a cloud and pixels an image may have (a 4K camera's 8.3 million fit).
inline constexpr std::size_t kMaxCloudPoints = std::size_t{1} << 24;
inline constexpr std::size_t kMaxImagePixels = std::size_t{1} << 24;

// The cloud's x, y, z (FLOAT32 fields, any point layout, either byte order) into
// capture->xyz; organized (capture->width, height) when the cloud's height is above 1.
// Non-finite points stay NaN. An error for a cloud without float x, y, z fields, with more
// than kMaxCloudPoints points, or with fewer bytes than its shape says.
std::string ReadCloud(const sensor_msgs::PointCloud2& cloud, SensorCapture* capture);

// A depth image (16UC1 millimetres or 32FC1 metres, as depth drivers publish) into
// capture->depth_mm or depth_m as it is, for the server to back-project through `camera` (its
// size must be the image's, its focal lengths positive). Images here and in ReadColour must
// hold the bytes their header says (an error otherwise, nothing read).
std::string ReadDepth(const sensor_msgs::Image& depth, const CameraModel& camera,
                      SensorCapture* capture);

// The colour image as BGR8 into capture->bgr (any encoding cv_bridge converts: rgb8, bgra8,
// mono8, ...).
std::string ReadColour(const sensor_msgs::Image& image, SensorCapture* capture);

// The intrinsics of K (fx, fy, cx, cy) and the image size.
CameraModel ReadCameraInfo(const sensor_msgs::CameraInfo& info);

// The named joints' positions into *joints; a name that is "" or not in the message leaves
// its value as it was. True when every non-empty name was found.
bool ReadJoints(const sensor_msgs::JointState& state, const std::string& head_pan_joint,
                const std::string& head_tilt_joint, const std::string& lift_joint, Joints* joints);

Pose3 ToPose3(const geometry_msgs::Transform& transform);
// The planar pose of a transform: x, y and the yaw of its rotation.
Pose2 ToPose2(const geometry_msgs::Transform& transform);
geometry_msgs::Pose ToPoseMessage(const Pose3& pose);
Pose3 ToPose3(const geometry_msgs::Pose& pose);

ferret_msgs::PlannedAction ToMessage(const PlannedStep& step, const std::string& map_frame,
                                     const ros::Time& stamp);
PlannedStep FromMessage(const ferret_msgs::PlannedAction& message);
ferret_msgs::ObjectBox ToMessage(const Box& box);

// For a node that publishes a capture as a robot's drivers would (the simulated robot): the
// organized cloud (x, y, z float32), its depth image (16UC1, millimetres), the BGR8 image, the
// CameraInfo (K and P from the intrinsics, no distortion), the camera in the base and the base
// in the map as transforms, the joints as a JointState.
sensor_msgs::PointCloud2 ToCloudMessage(const SensorCapture& capture, const std::string& frame,
                                        const ros::Time& stamp);
sensor_msgs::Image ToDepthMessage(const SensorCapture& capture, const std::string& frame,
                                  const ros::Time& stamp);
sensor_msgs::Image ToImageMessage(const SensorCapture& capture, const std::string& frame,
                                  const ros::Time& stamp);
sensor_msgs::CameraInfo ToCameraInfoMessage(const SensorCapture& capture, const std::string& frame,
                                            const ros::Time& stamp);
geometry_msgs::TransformStamped ToTransformMessage(const Pose3& child_in_parent,
                                                   const std::string& parent,
                                                   const std::string& child,
                                                   const ros::Time& stamp);
Pose3 PlanarPose3(const Pose2& pose);  // the 3D pose of a planar one (z = 0, yaw about +z)
sensor_msgs::JointState ToJointStateMessage(const SensorCapture& capture,
                                            const std::string& head_pan_joint,
                                            const std::string& head_tilt_joint,
                                            const std::string& lift_joint, const ros::Time& stamp);

}  // namespace ferret::client::ros_bridge
