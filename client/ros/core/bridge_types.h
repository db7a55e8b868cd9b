// The plain values a robot middleware adapter exchanges with ferret: a captured sensor frame,
// a planned action, the belief to draw. No ROS and no protobuf types: the ROS 1 adapter
// (client/ros/adapter, built as C++17 because the ROS 1 message headers do not compile as
// C++20) converts its messages to and from these, and a ROS 2 adapter would do the same.
//
// Conventions: metres and radians; poses are position plus a unit quaternion (w scalar),
// child-to-parent; the map frame is the workspace's; the camera's optical frame is z forward,
// x right, y down.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace ferret::client::ros_bridge {

struct Pose3 {
  double x = 0, y = 0, z = 0;
  double qw = 1, qx = 0, qy = 0, qz = 0;
};

struct Pose2 {
  double x = 0, y = 0, yaw = 0;
};

struct Joints {
  double head_pan = 0, head_tilt = 0, lift_height = 0;
};

struct CameraModel {
  std::uint32_t width = 0, height = 0;  // pixels
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

// What the robot's outcome report says about the last action it executed.
enum class ExecutionOutcome : std::uint8_t {
  kNone = 0,  // no action yet (the first frame of a search)
  kSucceeded = 1,
  kFailed = 2,
  kNotExecuted = 3,
};

// One frame as the robot captured it, with where the robot was.
struct SensorCapture {
  // Points in the camera's optical frame, 3 floats each, NaN where invalid. Organized when
  // width * height points: row-major, width and height the image's.
  std::vector<float> xyz;
  std::uint32_t width = 0, height = 0;  // 0 x 0: unorganized
  // Instead of xyz, the depth image as the camera's driver published it, camera.width x
  // camera.height pixels, row-major, forwarded as it is (the server back-projects it through
  // `camera`, a sixth of the bytes of the cloud for 16UC1): millimetres (16UC1, 0 = no
  // reading) or metres (32FC1, 0 or NaN = none). At most one of xyz, depth_mm, depth_m is set.
  std::vector<std::uint16_t> depth_mm;
  std::vector<float> depth_m;
  // The colour image, BGR8, width x height (empty: none).
  std::vector<std::uint8_t> bgr;
  CameraModel camera;
  Pose3 camera_in_base;  // the optical frame in the robot's base frame, at capture
  Pose2 base_in_map;     // localization estimate
  double head_pan = 0, head_tilt = 0, lift_height = 0;
  double stamp = 0;  // seconds, robot clock (informational)
  std::uint64_t last_action_id = 0;
  ExecutionOutcome last_outcome = ExecutionOutcome::kNone;
};

struct Box {
  Pose3 pose;                     // centre and orientation (a rotation about +z), map frame
  double yaw = 0;                 // the same rotation as an angle about +z
  double sx = 0, sy = 0, sz = 0;  // full side lengths
};

enum class ActionKind : std::uint8_t {
  kNone = 0,  // no action: the search stopped
  kMoveBase = 1,
  kMoveHead = 2,
  kMoveLift = 3,
  kRemoveObject = 4,
  kDeclareTarget = 5,
};

// One action ferretd planned, with what the executive needs to execute it.
struct PlannedStep {
  std::string session_id;
  std::uint64_t sequence = 0;   // the step it answers
  std::uint64_t action_id = 0;  // to echo in the outcome report
  ActionKind kind = ActionKind::kNone;
  std::string name;   // e.g. "move_base front"
  bool done = false;  // the search ends with this action
  bool overridden = false;
  std::uint32_t index = 0;             // base pose, head preset or lift level
  std::string config_name;             // that pose's, preset's or level's name
  Pose2 base_pose;                     // kMoveBase
  double head_pan = 0, head_tilt = 0;  // kMoveHead
  double lift_height = 0;              // kMoveLift
  std::uint64_t object_id = 0;         // kRemoveObject, kDeclareTarget (0: the unseen guess)
  Box box;                             // the object's box
  Pose3 grasp_pose, place_pose;        // kRemoveObject, map frame
  double probability = 0;              // kDeclareTarget: P(target)
  // The belief after this step.
  std::uint32_t objects = 0;
  std::uint64_t best_object_id = 0;
  double best_target_probability = 0;
  // Server-side seconds of the step (perception, belief update, replay, planning, queue).
  double server_seconds = 0;
};

struct ObjectView {
  std::uint64_t id = 0;
  Box box;
  double target_probability = 0;
  bool removed = false;
};

struct GuessCell {
  double x = 0, y = 0, z = 0;  // the cell's centre on its support surface
  double probability = 0;      // P(target there)
};

// The belief in a form to draw.
struct BeliefView {
  std::vector<ObjectView> objects;
  std::vector<GuessCell> guess;  // cells whose probability is at least the asked threshold
  double cell_size = 0;
  std::vector<std::pair<std::string, Pose2>> base_poses;
  std::uint64_t declared_object_id = 0;  // 0: none declared
};

}  // namespace ferret::client::ros_bridge
