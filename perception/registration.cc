#include "perception/registration.h"

#include <cmath>
#include <limits>
#include <unordered_map>

#include <fmt/format.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <Eigen/Eigenvalues>

namespace ferret::perception {

absl::Status RegistrationOptions::Validate() const {
  if (!(voxel_size > 0.0)) {
    return absl::InvalidArgumentError(
        fmt::format("RegistrationOptions::voxel_size = {}, must be > 0", voxel_size));
  }
  if (max_distances.empty()) {
    return absl::InvalidArgumentError("RegistrationOptions::max_distances is empty");
  }
  for (double d : max_distances) {
    if (!(d > 0.0)) {
      return absl::InvalidArgumentError(
          fmt::format("RegistrationOptions::max_distances holds {}, must be > 0", d));
    }
  }
  if (iterations_per_stage < 1 || min_correspondences < 3 || !(max_correction > 0.0)) {
    return absl::InvalidArgumentError(fmt::format(
        "RegistrationOptions: iterations_per_stage = {} (>= 1), min_correspondences = {} (>= 3), "
        "max_correction = {} (> 0)",
        iterations_per_stage, min_correspondences, max_correction));
  }
  return absl::OkStatus();
}

std::vector<Eigen::Vector3d> Downsample(const std::vector<Eigen::Vector3d>& points, double leaf) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr in(new pcl::PointCloud<pcl::PointXYZ>);
  in->reserve(points.size());
  for (const auto& p : points) {
    in->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                static_cast<float>(p.z())));
  }
  pcl::PointCloud<pcl::PointXYZ> out;
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(in);
  const auto l = static_cast<float>(leaf);
  grid.setLeafSize(l, l, l);
  grid.filter(out);
  std::vector<Eigen::Vector3d> result;
  result.reserve(out.size());
  for (const auto& p : out) result.emplace_back(p.x, p.y, p.z);
  return result;
}

// A hash grid of 2 cm cells: a query scans the cells within two rings (radius >= 4 cm), so a
// landmark farther than that is not found. Much cheaper than a kd-tree query here, and the
// stages that matter (8, 4, 2 cm) are served.
struct Landmarks::Impl {
  static constexpr double kCell = 0.02;
  std::unordered_map<std::int64_t, std::vector<Eigen::Vector3d>> cells;
  static Eigen::Vector3i CellOf(const Eigen::Vector3d& p) {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() / kCell)),
                           static_cast<int>(std::floor(p.y() / kCell)),
                           static_cast<int>(std::floor(p.z() / kCell)));
  }
  static std::int64_t Key(const Eigen::Vector3i& c) {
    return (static_cast<std::int64_t>(c.x() & 0x1FFFFF) << 42) |
           (static_cast<std::int64_t>(c.y() & 0x1FFFFF) << 21) |
           static_cast<std::int64_t>(c.z() & 0x1FFFFF);
  }
};

Landmarks::Landmarks(const std::vector<Eigen::Vector3d>& points)
    : impl_(std::make_unique<Impl>()), size_(points.size()) {
  for (const auto& p : points) impl_->cells[Impl::Key(Impl::CellOf(p))].push_back(p);
}

Landmarks::~Landmarks() = default;

bool Landmarks::Nearest(const Eigen::Vector3d& p, double max_distance, Eigen::Vector3d* q) const {
  if (size_ == 0) return false;
  const Eigen::Vector3i c = Impl::CellOf(p);
  const int ring = std::min(2, static_cast<int>(std::ceil(max_distance / Impl::kCell)));
  double best = max_distance * max_distance;
  bool found = false;
  for (int dx = -ring; dx <= ring; ++dx) {
    for (int dy = -ring; dy <= ring; ++dy) {
      for (int dz = -ring; dz <= ring; ++dz) {
        const auto it = impl_->cells.find(Impl::Key(c + Eigen::Vector3i(dx, dy, dz)));
        if (it == impl_->cells.end()) continue;
        for (const Eigen::Vector3d& r : it->second) {
          const double d = (r - p).squaredNorm();
          if (d <= best) {
            best = d;
            *q = r;
            found = true;
          }
        }
      }
    }
  }
  return found;
}

namespace {

// The closest point on the surface of `box` to `p`, and the face's outward normal.
void ClosestOnBox(const world::Box& box, const Eigen::Vector3d& p, Eigen::Vector3d* q,
                  Eigen::Vector3d* normal_map) {
  const Eigen::Vector3d local = box.ToBox(p);
  const Eigen::Vector3d h = box.extents / 2.0;
  Eigen::Vector3d c = local.cwiseMax(-h).cwiseMin(h);
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  const bool inside = (local.cwiseAbs() - h).maxCoeff() <= 0.0;
  if (inside) {
    int axis = 0;
    double best = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
      const double d = h[a] - std::abs(local[a]);
      if (d < best) {
        best = d;
        axis = a;
      }
    }
    const double sign = local[axis] >= 0.0 ? 1.0 : -1.0;
    c[axis] = sign * h[axis];
    n[axis] = sign;
  } else {
    // Outside: the normal of the face the clamped point lies on (the largest excess).
    const Eigen::Vector3d excess = local.cwiseAbs() - h;
    int axis = 0;
    excess.maxCoeff(&axis);
    n[axis] = local[axis] >= 0.0 ? 1.0 : -1.0;
  }
  *q = box.ToMap(c);
  *normal_map = Eigen::AngleAxisd(box.yaw, Eigen::Vector3d::UnitZ()) * n;
}

}  // namespace

namespace {

RegistrationResult Align(const std::vector<Eigen::Vector3d>& points_in_base,
                         const std::vector<world::Box>& furniture, bool floor,
                         const Pose2D& initial, const RegistrationOptions& options,
                         const Landmarks* landmarks) {
  RegistrationResult result;
  result.pose = initial;
  if (!options.enabled || furniture.empty() || points_in_base.empty()) return result;
  const bool use_landmarks = landmarks != nullptr && !landmarks->empty();
  result.used_landmarks = use_landmarks;
  Pose2D pose = initial;
  int correspondences = 0;
  Eigen::Matrix3d last_jtj = Eigen::Matrix3d::Zero();
  // Landmark correspondences, looked up in every iteration.
  std::vector<Eigen::Vector3d> landmark_of(use_landmarks ? points_in_base.size() : 0);
  std::vector<char> has_landmark(landmark_of.size(), 0);
  for (const double max_d : options.max_distances) {
    for (int it = 0; it < options.iterations_per_stage; ++it) {
      const bool lookup = use_landmarks;
      ++result.iterations;
      const Eigen::Isometry3d t = pose.ToIsometry();
      const Eigen::Vector2d origin(pose.x, pose.y);
      Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
      Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
      correspondences = 0;
      for (std::size_t i = 0; i < points_in_base.size(); ++i) {
        const Eigen::Vector3d p = t * points_in_base[i];
        double best = floor ? std::abs(p.z()) : std::numeric_limits<double>::infinity();
        Eigen::Vector3d q_best = Eigen::Vector3d(p.x(), p.y(), 0.0);
        Eigen::Vector3d n_best = Eigen::Vector3d::UnitZ();
        for (const world::Box& box : furniture) {
          Eigen::Vector3d q, n;
          ClosestOnBox(box, p, &q, &n);
          const double d = (p - q).norm();
          if (d < best) {
            best = d;
            q_best = q;
            n_best = n;
          }
        }
        const Eigen::Vector2d arm = p.head<2>() - origin;
        if (lookup) {
          has_landmark[i] = landmarks->Nearest(p, std::min(best, max_d), &landmark_of[i]) ? 1 : 0;
        }
        if (use_landmarks && has_landmark[i] != 0) {
          const Eigen::Vector3d& landmark = landmark_of[i];
          // Point to point in the plane: both directions at once.
          const Eigen::Vector3d jx(1.0, 0.0, -arm.y()), jy(0.0, 1.0, arm.x());
          jtj += jx * jx.transpose() + jy * jy.transpose();
          jtr += jx * (p.x() - landmark.x()) + jy * (p.y() - landmark.y());
          ++correspondences;
          continue;
        }
        if (best > max_d || std::abs(n_best.z()) > 0.5) continue;  // far, or a horizontal face
        const Eigen::Vector2d n2 = n_best.head<2>();
        const double r = n2.dot(p.head<2>() - q_best.head<2>());
        // d r / d(dx, dy, dyaw) with the rotation about the base origin.
        const Eigen::Vector3d j(n2.x(), n2.y(), n2.dot(Eigen::Vector2d(-arm.y(), arm.x())));
        jtj += j * j.transpose();
        jtr += j * r;
        ++correspondences;
      }
      if (correspondences < options.min_correspondences) {
        result.pose = initial;
        return result;
      }
      last_jtj = jtj;
      // Damped: directions the faces do not constrain stay where they are.
      const double lambda = 1e-3 * jtj.trace() / 3.0 + 1e-9;
      const Eigen::Vector3d delta = -(jtj + lambda * Eigen::Matrix3d::Identity()).ldlt().solve(jtr);
      pose.x += delta.x();
      pose.y += delta.y();
      pose.yaw += delta.z();
      if (delta.head<2>().norm() < 1e-5 && std::abs(delta.z()) < 1e-5) break;
    }
  }
  if (std::hypot(pose.x - initial.x, pose.y - initial.y) > options.max_correction) {
    result.pose = initial;
    return result;
  }
  // Fitness over all points with the final pose.
  const Eigen::Isometry3d t = pose.ToIsometry();
  const double max_d = options.max_distances.back();
  int inliers = 0;
  double sq = 0.0;
  for (const Eigen::Vector3d& pb : points_in_base) {
    const Eigen::Vector3d p = t * pb;
    double best = floor ? std::abs(p.z()) : std::numeric_limits<double>::infinity();
    for (const world::Box& box : furniture) {
      Eigen::Vector3d q, n;
      ClosestOnBox(box, p, &q, &n);
      best = std::min(best, (p - q).norm());
    }
    if (best <= max_d) {
      ++inliers;
      sq += best * best;
    }
  }
  // Yaw in radians is scaled by a 1 m lever so that the eigenvalues compare with x and y.
  Eigen::Matrix3d scaled = last_jtj / std::max(correspondences, 1);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scaled);
  result.information = eig.eigenvalues().minCoeff();
  result.converged = result.information >= options.min_information;
  result.pose = result.converged ? pose : initial;
  if (!result.converged && options.correct_observed_directions) {
    // The correction in the directions the view does observe (eigenvalues at least
    // min_information), the reported pose in the others: a table's front face fixes x and yaw
    // though not y, and a yaw error of a few degrees is the larger error at a metre.
    const Eigen::Vector3d step(pose.x - initial.x, pose.y - initial.y, pose.yaw - initial.yaw);
    Eigen::Vector3d kept = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      if (eig.eigenvalues()[k] < options.min_information) continue;
      const Eigen::Vector3d v = eig.eigenvectors().col(k);
      kept += v * v.dot(step);
      ++result.observed_directions;
    }
    result.pose = {initial.x + kept.x(), initial.y + kept.y(), initial.yaw + kept.z()};
  } else if (result.converged) {
    result.observed_directions = 3;
  }
  result.correspondences = correspondences;
  result.fitness = static_cast<double>(inliers) / static_cast<double>(points_in_base.size());
  result.rmse = inliers > 0 ? std::sqrt(sq / inliers) : 0.0;
  return result;
}

}  // namespace

RegistrationResult RegisterToMap(const std::vector<Eigen::Vector3d>& points_in_base,
                                 const std::vector<world::Box>& furniture, bool floor,
                                 const Pose2D& initial, const RegistrationOptions& options,
                                 const Landmarks* landmarks) {
  RegistrationResult result = Align(points_in_base, furniture, floor, initial, options, nullptr);
  if (result.converged || landmarks == nullptr || landmarks->empty()) return result;
  // The landmark pass on at most 5000 evenly spread points.
  std::vector<Eigen::Vector3d> sample;
  const std::size_t stride = points_in_base.size() / 5000 + 1;
  for (std::size_t i = 0; i < points_in_base.size(); i += stride)
    sample.push_back(points_in_base[i]);
  RegistrationResult second = Align(sample, furniture, floor, initial, options, landmarks);
  second.iterations += result.iterations;
  return second.converged ? second : result;
}

}  // namespace ferret::perception
