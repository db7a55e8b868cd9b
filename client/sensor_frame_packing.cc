#include "client/sensor_frame_packing.h"

#include <bit>
#include <cmath>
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

ferret::v1::PointCloud PackXyzFloats(std::span<const float> xyz, std::uint32_t width,
                                     std::uint32_t height) {
  ferret::v1::PointCloud cloud;
  const std::size_t points = xyz.size() / 3;
  if (xyz.size() % 3 != 0 || (width == 0) != (height == 0) ||
      (width != 0 && static_cast<std::size_t>(width) * height != points)) {
    return cloud;
  }
  cloud.set_encoding(ferret::v1::PointCloud::ENCODING_XYZ_F32);
  cloud.set_width(width);
  cloud.set_height(height);
  cloud.mutable_data()->assign(reinterpret_cast<const char*>(xyz.data()), xyz.size_bytes());
  return cloud;
}

ferret::v1::PointCloud PackXyzRgb(std::span<const Eigen::Vector3f> points,
                                  std::span<const std::uint32_t> rgb, std::uint32_t width,
                                  std::uint32_t height) {
  if (rgb.size() != points.size()) return {};
  return Pack(points, rgb, width, height);
}

std::uint16_t DepthMillimetres(float z) {
  if (!std::isfinite(z) || !(z > 0.0f) || !(z * 1000.0f < 65535.5f)) return 0;
  return static_cast<std::uint16_t>(std::lround(z * 1000.0f));
}

ferret::v1::DepthImage PackDepthMono16(std::span<const Eigen::Vector3f> points, std::uint32_t width,
                                       std::uint32_t height) {
  ferret::v1::DepthImage depth;
  depth.set_encoding(ferret::v1::DepthImage::ENCODING_MONO16_MM);
  depth.set_width(width);
  depth.set_height(height);
  if (width == 0 || static_cast<std::size_t>(width) * height != points.size()) return depth;
  std::string* data = depth.mutable_data();
  data->resize(points.size() * 2);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::uint16_t mm = DepthMillimetres(points[i].z());
    std::memcpy(data->data() + 2 * i, &mm, 2);
  }
  return depth;
}

FrameGeometry FrameGeometryFromName(std::string_view name) {
  return name == "depth" ? FrameGeometry::kDepth16 : FrameGeometry::kCloud;
}

ferret::v1::SensorFrame PackSensorFrame(std::span<const Eigen::Vector3f> points,
                                        std::uint32_t width, std::uint32_t height,
                                        std::span<const std::uint8_t> bgr,
                                        const world::Intrinsics& in,
                                        const Eigen::Isometry3d& camera_in_base,
                                        FrameGeometry geometry) {
  ferret::v1::SensorFrame f;
  if (geometry == FrameGeometry::kDepth16) {
    *f.mutable_depth() = PackDepthMono16(points, width, height);
  } else {
    *f.mutable_cloud() = PackXyzOrganized(points, width, height);
  }
  ferret::v1::Image* image = f.mutable_image();
  image->set_encoding(ferret::v1::Image::ENCODING_BGR8);
  image->set_width(width);
  image->set_height(height);
  image->set_data(std::string(bgr.begin(), bgr.end()));
  ferret::v1::CameraIntrinsics* ci = f.mutable_intrinsics();
  ci->set_width(static_cast<std::uint32_t>(in.width));
  ci->set_height(static_cast<std::uint32_t>(in.height));
  ci->set_fx(in.fx);
  ci->set_fy(in.fy);
  ci->set_cx(in.cx);
  ci->set_cy(in.cy);
  const Eigen::Quaterniond q(camera_in_base.linear());
  ferret::v1::Pose* pose = f.mutable_camera_pose();
  pose->mutable_position()->set_x(camera_in_base.translation().x());
  pose->mutable_position()->set_y(camera_in_base.translation().y());
  pose->mutable_position()->set_z(camera_in_base.translation().z());
  pose->mutable_orientation()->set_w(q.w());
  pose->mutable_orientation()->set_x(q.x());
  pose->mutable_orientation()->set_y(q.y());
  pose->mutable_orientation()->set_z(q.z());
  return f;
}

}  // namespace ferret::client
