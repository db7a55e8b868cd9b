#include "perception/pcd_io.h"

#include <filesystem>

#include <fmt/format.h>
#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>

#include "perception/pcl_bridge.h"

namespace ferret::perception {

absl::StatusOr<PointCloud> LoadPcd(const std::string& path) {
  if (!std::filesystem::exists(path)) {
    return absl::NotFoundError(fmt::format("no PCD file at {}", path));
  }
  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  bool colour = false;
  try {
    pcl::PCLPointCloud2 blob;
    if (pcl::io::loadPCDFile(path, blob) != 0) {
      return absl::InvalidArgumentError(fmt::format("{} is not a readable PCD file", path));
    }
    // Colours come as "rgb" (float-packed) or "rgba" (uint32); PCL matches fields by name.
    for (auto& field : blob.fields) {
      if (field.name == "rgba") field.name = "rgb";
      colour |= field.name == "rgb";
    }
    if (colour) {
      pcl::fromPCLPointCloud2(blob, cloud);
    } else {
      pcl::PointCloud<pcl::PointXYZ> xyz;
      pcl::fromPCLPointCloud2(blob, xyz);
      pcl::copyPointCloud(xyz, cloud);
    }
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(fmt::format("{}: {}", path, e.what()));
  }
  if (cloud.empty()) return absl::InvalidArgumentError(fmt::format("{} holds no points", path));
  PointCloud out = FromPcl(cloud);
  if (!colour) out.rgb.clear();  // no colour, not black
  return out;
}

absl::Status SavePcd(const std::string& path, const PointCloud& cloud) {
  try {
    int written = 0;
    if (cloud.rgb.empty()) {
      pcl::PointCloud<pcl::PointXYZ> out;
      out.resize(cloud.points.size());
      for (std::size_t i = 0; i < cloud.points.size(); ++i) {
        out[i].x = cloud.points[i].x();
        out[i].y = cloud.points[i].y();
        out[i].z = cloud.points[i].z();
      }
      if (cloud.organized()) {
        out.width = cloud.width;
        out.height = cloud.height;
      }
      out.is_dense = false;
      written = pcl::io::savePCDFileBinary(path, out);
    } else {
      pcl::PointCloud<pcl::PointXYZRGB> out = ToPcl(cloud);
      out.is_dense = false;
      written = pcl::io::savePCDFileBinary(path, out);
    }
    if (written != 0) return absl::InvalidArgumentError(fmt::format("cannot write {}", path));
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(fmt::format("cannot write {}: {}", path, e.what()));
  }
  return absl::OkStatus();
}

Image ColourImage(const PointCloud& cloud) {
  Image image;
  if (!cloud.organized()) return image;
  image.width = static_cast<int>(cloud.width);
  image.height = static_cast<int>(cloud.height);
  image.bgr.assign(cloud.points.size() * 3, 0);
  if (cloud.rgb.size() != cloud.points.size()) return image;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    image.bgr[i * 3 + 0] = static_cast<std::uint8_t>(cloud.rgb[i] & 0xFF);
    image.bgr[i * 3 + 1] = static_cast<std::uint8_t>((cloud.rgb[i] >> 8) & 0xFF);
    image.bgr[i * 3 + 2] = static_cast<std::uint8_t>((cloud.rgb[i] >> 16) & 0xFF);
  }
  return image;
}

}  // namespace ferret::perception
