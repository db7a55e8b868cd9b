// PointCloud: the perception module's own cloud type, what server/ converts the wire format
// into and what every perception stage takes. Kept free of PCL so that headers stay light;
// pcl_bridge.h converts to PCL inside the few translation units that need it.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include "absl/status/status.h"

namespace ferret::perception {

// Limits that a cloud must respect before any stage runs.
struct CloudLimits {
  std::size_t max_points = 4'000'000;  // a 640x480 frame is 307,200
  std::size_t min_valid_points = 1;    // points with all-finite coordinates

  // Names the field, the value and the rule on failure.
  absl::Status Validate() const;
};

// Points in the camera optical frame (metres), optionally organized on the image grid.
struct PointCloud {
  std::vector<Eigen::Vector3f> points;  // NaN coordinates mark invalid points
  std::vector<std::uint32_t> rgb;       // empty, or one 0x00RRGGBB per point
  std::uint32_t width = 0;              // organized: width * height == points.size()
  std::uint32_t height = 0;             // unorganized: both 0

  bool organized() const { return width != 0 && height != 0; }
  std::size_t CountValid() const;

  // INVALID_ARGUMENT for an inconsistent cloud (colour count, organized shape) or one with
  // fewer valid points than limits.min_valid_points; RESOURCE_EXHAUSTED when it has more than
  // limits.max_points.
  absl::Status Validate(const CloudLimits& limits) const;
};

}  // namespace ferret::perception
