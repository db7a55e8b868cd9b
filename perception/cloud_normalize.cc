#include "perception/cloud_normalize.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <fmt/format.h>

namespace ferret::perception {

double CloudUnitScale(const PointCloud& cloud) {
  // Every frame pays for this: a sample of a few thousand points tells metres from
  // millimetres (a factor of 1000 apart) as well as all of them.
  const std::size_t stride = std::max<std::size_t>(1, cloud.points.size() / 4096);
  std::vector<float> depth;
  depth.reserve(cloud.points.size() / stride + 1);
  for (std::size_t i = 0; i < cloud.points.size(); i += stride) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (p.allFinite()) depth.push_back(std::abs(p.z()));
  }
  if (depth.empty()) return 1.0;
  const auto mid = depth.begin() + static_cast<std::ptrdiff_t>(depth.size() / 2);
  std::nth_element(depth.begin(), mid, depth.end());
  return *mid > 30.0F ? 0.001 : 1.0;
}

void ScaleCloud(PointCloud* cloud, double scale) {
  const auto s = static_cast<float>(scale);
  for (Eigen::Vector3f& p : cloud->points) p *= s;
}

absl::StatusOr<PointCloud> OrganizeOnImageGrid(const PointCloud& cloud, const world::Intrinsics& in,
                                               std::size_t* dropped) {
  const auto w = static_cast<std::size_t>(in.width), h = static_cast<std::size_t>(in.height);
  PointCloud out;
  out.width = static_cast<std::uint32_t>(w);
  out.height = static_cast<std::uint32_t>(h);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  out.points.assign(w * h, Eigen::Vector3f(nan, nan, nan));
  const bool colour = !cloud.rgb.empty();
  if (colour) out.rgb.assign(w * h, 0);
  std::size_t placed = 0, lost = 0;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!p.allFinite()) continue;
    if (!(p.z() > 0.0F)) {
      ++lost;
      continue;
    }
    const double u = in.fx * p.x() / p.z() + in.cx, v = in.fy * p.y() / p.z() + in.cy;
    const long c = std::lround(u), r = std::lround(v);
    if (c < 0 || r < 0 || c >= static_cast<long>(w) || r >= static_cast<long>(h)) {
      ++lost;
      continue;
    }
    const std::size_t k = static_cast<std::size_t>(r) * w + static_cast<std::size_t>(c);
    Eigen::Vector3f& slot = out.points[k];
    if (slot.allFinite()) {
      ++lost;  // one of the two is hidden
      if (slot.z() <= p.z()) continue;
    } else {
      ++placed;
    }
    slot = p;
    if (colour) out.rgb[k] = cloud.rgb[i];
  }
  if (dropped != nullptr) *dropped = lost;
  if (placed == 0) {
    return absl::InvalidArgumentError(fmt::format(
        "none of the cloud's points falls in the {}x{} image of its intrinsics (fx {:.1f}, cx "
        "{:.1f}): are the points in the camera's optical frame (z forward, metres)?",
        w, h, in.fx, in.cx));
  }
  return out;
}

}  // namespace ferret::perception
