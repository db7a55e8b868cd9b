// Conversion between PointCloud and PCL's cloud type. Include only from the translation units
// that run PCL algorithms: PCL headers dominate compile time.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "perception/point_cloud.h"

namespace ferret::perception {

// Copies points (and colours when present) into a PCL cloud, keeping the organized shape and
// NaN points (is_dense is false when any point is invalid).
pcl::PointCloud<pcl::PointXYZRGB> ToPcl(const PointCloud& cloud);

// The inverse of ToPcl; colours are kept.
PointCloud FromPcl(const pcl::PointCloud<pcl::PointXYZRGB>& cloud);

}  // namespace ferret::perception
