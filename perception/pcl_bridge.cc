#include "perception/pcl_bridge.h"

#include <cmath>

namespace ferret::perception {

pcl::PointCloud<pcl::PointXYZRGB> ToPcl(const PointCloud& cloud) {
  pcl::PointCloud<pcl::PointXYZRGB> out;
  out.resize(cloud.points.size());
  bool dense = true;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    pcl::PointXYZRGB& q = out[i];
    q.x = p.x();
    q.y = p.y();
    q.z = p.z();
    q.rgba = cloud.rgb.empty() ? 0xFFFFFFFFu : (0xFF000000u | cloud.rgb[i]);
    dense = dense && std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
  }
  if (cloud.organized()) {
    out.width = cloud.width;
    out.height = cloud.height;
  } else {
    out.width = static_cast<std::uint32_t>(cloud.points.size());
    out.height = 1;
  }
  out.is_dense = dense;
  return out;
}

PointCloud FromPcl(const pcl::PointCloud<pcl::PointXYZRGB>& cloud) {
  PointCloud out;
  out.points.reserve(cloud.size());
  out.rgb.reserve(cloud.size());
  for (const auto& q : cloud) {
    out.points.emplace_back(q.x, q.y, q.z);
    out.rgb.push_back(q.rgba & 0x00FFFFFFu);
  }
  if (cloud.height > 1) {
    out.width = cloud.width;
    out.height = cloud.height;
  }
  return out;
}

}  // namespace ferret::perception
