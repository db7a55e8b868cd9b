// Move-ability (appendix D): how likely the robot can pick an object away, r_move in [0, 1].
//
// Geometric antipodal grasps, after GPD's candidate sampling without its learned classifier:
// points are sampled on the object's cluster; at each one the gripper closes along the normal
// of the object box's face it lies on (side grasps close along x or y, top grasps along the
// narrower horizontal axis), and the candidate is antipodal when the opposite face is within the
// gripper's opening. The candidates' centres are reduced by k-means to k representative grasps;
// r_move is the share of candidates whose representative is reachable from a base pose the
// robot has visited, under the reach model below.
//
// The box is fitted to fused points, which the registration's residual and the voxels widen
// (in ferret-sim's shelf_3 an 8 cm box is fitted 9.3-9.5 cm wide, a 9 cm jar 9.7 cm): a
// candidate across a box wider than the opening by less than `width_error` counts with a weight
// falling linearly from 1 to 0 over that margin, so that a graspable object measured a little
// too wide keeps a chance (failed removals lower it, ModelOptions::failed_removal_discount)
// instead of never being tried. An object wider than that on every axis gets 0.
//
// Reach model: the shoulder sits at `shoulder_in_base` (x forward, z up; raised by the lift
// level) and reaches every point within `arm_reach` of it. For a pick the robot may drive up
// to `approach` metres straight ahead from a visited stand-off pose (towards the furniture, as
// a pick behaviour does), so the shoulder positions along that segment all count.
// Fetch-like: shoulder (0.12, 0, 0.73) m, reach 0.9 m (the robot model's arm_reach);
// Stretch-like: mast shoulder (0.0, -0.1, 0.6) m, reach 0.6 m.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "perception/frame.h"
#include "world/workspace.h"

namespace ferret::perception {

struct ReachModel {
  Eigen::Vector3d shoulder_in_base{0.12, 0.0, 0.73};
  double arm_reach = 0.9;
  double gripper_max_opening = 0.10;
  double grasp_margin = 0.01;  // opening left over on an antipodal grasp
  double approach = 0.4;       // metres driven ahead of a stand-off pose for a pick

  static ReachModel For(const world::RobotModel& robot);
};

struct MoveabilityOptions {
  int samples = 120;
  int representatives = 5;  // k of k-means
  std::uint64_t seed = 7;
  double width_error = 0.02;  // metres a fitted box may be wider than its object (>= 0)

  absl::Status Validate() const;
};

struct MoveabilityResult {
  double r_move = 0.0;
  int candidates = 0;  // antipodal grasp candidates (any weight above 0)
  int reachable_representatives = 0;
};

// `visited`: base poses the robot has been at, with the lift heights available.
MoveabilityResult EstimateMoveability(const std::vector<Eigen::Vector3d>& points,
                                      const world::Box& box, const std::vector<Pose2D>& visited,
                                      const std::vector<double>& lift_heights,
                                      const ReachModel& reach, const MoveabilityOptions& options);

}  // namespace ferret::perception
