#include "perception/moveability.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "world/rng.h"

namespace ferret::perception {

ReachModel ReachModel::For(const world::RobotModel& robot) {
  ReachModel r;
  if (robot.name == "stretch") {
    r.shoulder_in_base = Eigen::Vector3d(0.0, -0.1, 0.6);
    r.arm_reach = 0.6;
    r.approach = 0.3;
  } else {
    r.arm_reach = robot.arm_reach;
  }
  r.gripper_max_opening = robot.gripper_max_opening;
  return r;
}

absl::Status MoveabilityOptions::Validate() const {
  if (samples < 1 || representatives < 1) {
    return absl::InvalidArgumentError(
        fmt::format("MoveabilityOptions: samples = {} and representatives = {} must be >= 1",
                    samples, representatives));
  }
  if (!(width_error >= 0.0 && width_error < 1.0)) {
    return absl::InvalidArgumentError(
        fmt::format("MoveabilityOptions: width_error = {} m, must be in [0, 1)", width_error));
  }
  return absl::OkStatus();
}

MoveabilityResult EstimateMoveability(const std::vector<Eigen::Vector3d>& points,
                                      const world::Box& box, const std::vector<Pose2D>& visited,
                                      const std::vector<double>& lift_heights,
                                      const ReachModel& reach, const MoveabilityOptions& options) {
  MoveabilityResult result;
  if (points.empty()) return result;
  const double opening = reach.gripper_max_opening - reach.grasp_margin;
  const Eigen::Vector3d h = box.extents / 2.0;
  world::Rng rng(options.seed);
  std::vector<cv::Point3f> centres;
  std::vector<double> weights;  // per candidate: how sure the grasp fits across the box
  for (int s = 0; s < options.samples; ++s) {
    const Eigen::Vector3d& p = points[rng.UniformInt(static_cast<std::uint32_t>(points.size()))];
    const Eigen::Vector3d local = box.ToBox(p);
    // The face the point lies on: the axis where it is closest to the surface.
    int axis = 0;
    double best = 1e18;
    for (int a = 0; a < 3; ++a) {
      const double d = h[a] - std::abs(local[a]);
      if (d < best) {
        best = d;
        axis = a;
      }
    }
    // A top point is grasped from above, closing along the narrower horizontal axis.
    const int closing = axis == 2 ? (box.extents.x() <= box.extents.y() ? 0 : 1) : axis;
    const double width = box.extents[closing];
    double weight = 1.0;
    if (width > opening) {
      if (!(width < opening + options.width_error)) continue;
      weight = (opening + options.width_error - width) / options.width_error;
    }
    Eigen::Vector3d c = local;
    c[closing] = 0.0;  // midway between the two contacts
    if (axis == 2) c.z() = h.z() - std::min(0.03, h.z());
    const Eigen::Vector3d g = box.ToMap(c);
    centres.emplace_back(static_cast<float>(g.x()), static_cast<float>(g.y()),
                         static_cast<float>(g.z()));
    weights.push_back(weight);
  }
  result.candidates = static_cast<int>(centres.size());
  if (centres.empty()) return result;
  const int k = std::min<int>(options.representatives, static_cast<int>(centres.size()));
  cv::Mat labels, reps;
  try {
    cv::setRNGSeed(static_cast<int>(options.seed));
    cv::kmeans(cv::Mat(centres).reshape(1), k, labels,
               cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 20, 1e-4), 2,
               cv::KMEANS_PP_CENTERS, reps);
  } catch (const cv::Exception&) {
    return result;
  }
  std::vector<bool> reachable(static_cast<std::size_t>(k), false);
  const std::vector<double> lifts = lift_heights.empty() ? std::vector<double>{0.0} : lift_heights;
  for (int i = 0; i < k; ++i) {
    const Eigen::Vector3d g(reps.at<float>(i, 0), reps.at<float>(i, 1), reps.at<float>(i, 2));
    for (const Pose2D& b : visited) {
      for (const double lift : lifts) {
        // The closest shoulder position on the approach segment.
        const Eigen::Isometry3d base = b.ToIsometry();
        const Eigen::Vector3d start =
            base * (reach.shoulder_in_base + Eigen::Vector3d(0.0, 0.0, lift));
        const Eigen::Vector3d ahead = base.linear() * Eigen::Vector3d::UnitX();
        const double s = std::clamp((g - start).dot(ahead), 0.0, reach.approach);
        if ((g - (start + s * ahead)).norm() <= reach.arm_reach) {
          reachable[static_cast<std::size_t>(i)] = true;
        }
      }
    }
    if (reachable[static_cast<std::size_t>(i)]) ++result.reachable_representatives;
  }
  double good = 0.0;
  for (int r = 0; r < labels.rows; ++r) {
    if (reachable[static_cast<std::size_t>(labels.at<int>(r, 0))]) {
      good += weights[static_cast<std::size_t>(r)];
    }
  }
  result.r_move = good / static_cast<double>(labels.rows);
  return result;
}

}  // namespace ferret::perception
