#include "client/sensor_frame_packing.h"

#include <bit>
#include <cstring>
#include <string>

namespace ferret::client {
namespace {

static_assert(std::endian::native == std::endian::little,
              "ferret's packed clouds are little-endian; add byte swapping for this platform");

void AppendFloat(std::string& out, float v) {
  char bytes[sizeof v];
  std::memcpy(bytes, &v, sizeof v);
  out.append(bytes, sizeof v);
}

ferret::v1::PointCloud Pack(std::span<const Eigen::Vector3f> points,
                            std::span<const std::uint32_t> rgb, std::uint32_t width,
                            std::uint32_t height) {
  ferret::v1::PointCloud cloud;
  const bool with_rgb = !rgb.empty();
  if ((with_rgb && rgb.size() != points.size()) ||
      ((width != 0 || height != 0) && static_cast<std::size_t>(width) * height != points.size())) {
    return cloud;
  }
  cloud.set_encoding(with_rgb ? ferret::v1::PointCloud::ENCODING_XYZRGB_F32
                              : ferret::v1::PointCloud::ENCODING_XYZ_F32);
  cloud.set_width(width);
  cloud.set_height(height);
  std::string* data = cloud.mutable_data();
  data->reserve(points.size() * (with_rgb ? 16 : 12));
  for (std::size_t i = 0; i < points.size(); ++i) {
    AppendFloat(*data, points[i].x());
    AppendFloat(*data, points[i].y());
    AppendFloat(*data, points[i].z());
    if (with_rgb) AppendFloat(*data, std::bit_cast<float>(rgb[i] & 0x00FFFFFFu));
  }
  return cloud;
}

}  // namespace

ferret::v1::PointCloud PackXyz(std::span<const Eigen::Vector3f> points) {
  return Pack(points, {}, 0, 0);
}

ferret::v1::PointCloud PackXyzOrganized(std::span<const Eigen::Vector3f> points,
                                        std::uint32_t width, std::uint32_t height) {
  if (width == 0 || height == 0) return {};
  return Pack(points, {}, width, height);
}

ferret::v1::PointCloud PackXyzRgb(std::span<const Eigen::Vector3f> points,
                                  std::span<const std::uint32_t> rgb, std::uint32_t width,
                                  std::uint32_t height) {
  if (rgb.size() != points.size()) return {};
  return Pack(points, rgb, width, height);
}

}  // namespace ferret::client
