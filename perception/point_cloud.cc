#include "perception/point_cloud.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace ferret::perception {

absl::Status CloudLimits::Validate() const {
  if (max_points == 0) {
    return absl::InvalidArgumentError("CloudLimits::max_points = 0, must be >= 1");
  }
  if (min_valid_points > max_points) {
    return absl::InvalidArgumentError(
        fmt::format("CloudLimits::min_valid_points = {}, must be <= max_points = {}",
                    min_valid_points, max_points));
  }
  return absl::OkStatus();
}

std::size_t PointCloud::CountValid() const {
  return static_cast<std::size_t>(std::count_if(points.begin(), points.end(), [](const auto& p) {
    return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
  }));
}

absl::Status PointCloud::Validate(const CloudLimits& limits) const {
  if (points.size() > limits.max_points) {
    return absl::ResourceExhaustedError(fmt::format(
        "point cloud has {} points, more than the limit of {}", points.size(), limits.max_points));
  }
  if (!rgb.empty() && rgb.size() != points.size()) {
    return absl::InvalidArgumentError(
        fmt::format("point cloud has {} colours for {} points", rgb.size(), points.size()));
  }
  if ((width == 0) != (height == 0)) {
    return absl::InvalidArgumentError(fmt::format(
        "point cloud is {}x{}: width and height must both be 0 (unorganized) or both > 0", width,
        height));
  }
  if (organized() && static_cast<std::size_t>(width) * height != points.size()) {
    return absl::InvalidArgumentError(
        fmt::format("organized point cloud is {}x{} = {} points but holds {}", width, height,
                    static_cast<std::size_t>(width) * height, points.size()));
  }
  const std::size_t valid = CountValid();
  if (valid < limits.min_valid_points) {
    return absl::InvalidArgumentError(
        fmt::format("point cloud has {} valid (finite) points of {}, needs at least {}", valid,
                    points.size(), limits.min_valid_points));
  }
  return absl::OkStatus();
}

}  // namespace ferret::perception
