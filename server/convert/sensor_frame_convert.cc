#include "server/convert/sensor_frame_convert.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include <fmt/format.h>

#include "perception/cloud_normalize.h"
#include "perception/depth_image.h"
#include "server/convert/geometry_convert.h"
#include "server/convert/point_cloud_convert.h"

namespace ferret::server {

namespace os = planner::object_search;

absl::StatusOr<perception::Image> ImageFromProto(const v1::Image& image,
                                                 const perception::ImageLimits& limits) {
  perception::ImageEncoding encoding = perception::ImageEncoding::kPng;
  switch (image.encoding()) {
    case v1::Image::ENCODING_PNG:
      encoding = perception::ImageEncoding::kPng;
      break;
    case v1::Image::ENCODING_JPEG:
      encoding = perception::ImageEncoding::kJpeg;
      break;
    case v1::Image::ENCODING_RGB8:
      encoding = perception::ImageEncoding::kRgb8;
      break;
    case v1::Image::ENCODING_BGR8:
      encoding = perception::ImageEncoding::kBgr8;
      break;
    case v1::Image::ENCODING_MONO8:
      encoding = perception::ImageEncoding::kMono8;
      break;
    default:
      return absl::InvalidArgumentError(fmt::format("image.encoding = {}, unknown or unspecified",
                                                    static_cast<int>(image.encoding())));
  }
  auto decoded = perception::DecodeImage(image.data(), encoding, static_cast<int>(image.width()),
                                         static_cast<int>(image.height()), limits);
  if (!decoded.ok()) {
    return absl::InvalidArgumentError(
        fmt::format("image: {}", std::string(decoded.status().message())));
  }
  return decoded;
}

absl::StatusOr<perception::PointCloud> DepthFromProto(const v1::DepthImage& depth,
                                                      const world::Intrinsics& intrinsics,
                                                      const perception::CloudLimits& limits) {
  perception::DepthEncoding encoding = perception::DepthEncoding::kMono16Millimetres;
  switch (depth.encoding()) {
    case v1::DepthImage::ENCODING_MONO16_MM:
      encoding = perception::DepthEncoding::kMono16Millimetres;
      break;
    case v1::DepthImage::ENCODING_PNG16_MM:
      encoding = perception::DepthEncoding::kPng16Millimetres;
      break;
    case v1::DepthImage::ENCODING_F32_M:
      encoding = perception::DepthEncoding::kFloat32Metres;
      break;
    default:
      return absl::InvalidArgumentError(
          fmt::format("sensor_frame.depth.encoding = {}, unknown or unspecified",
                      static_cast<int>(depth.encoding())));
  }
  // Sizes beyond int are refused here, before the decoder sees them.
  constexpr std::uint32_t kMaxSide = 1u << 20;
  if (depth.width() > kMaxSide || depth.height() > kMaxSide) {
    return absl::InvalidArgumentError(fmt::format("sensor_frame.depth is {}x{}, at most {} a side",
                                                  depth.width(), depth.height(), kMaxSide));
  }
  auto cloud = perception::CloudFromDepth(depth.data(), encoding, static_cast<int>(depth.width()),
                                          static_cast<int>(depth.height()), intrinsics, limits);
  if (!cloud.ok()) {
    return absl::Status(cloud.status().code(), fmt::format("sensor_frame.depth: {}",
                                                           std::string(cloud.status().message())));
  }
  return cloud;
}

absl::StatusOr<SensorObservation> SensorFrameFromProto(
    const v1::Observation& observation, const world::Workspace& workspace,
    const ObservationLimits& limits, const perception::CloudLimits& cloud_limits,
    const perception::ImageLimits& image_limits) {
  if (!observation.has_sensor_frame()) {
    return absl::InvalidArgumentError("observation has no sensor_frame");
  }
  auto robot = RobotFromProto(observation, workspace, limits);
  if (!robot.ok()) return robot.status();
  const v1::SensorFrame& f = observation.sensor_frame();
  SensorObservation out;
  out.measurement = *std::move(robot);
  auto intrinsics =
      IntrinsicsFromProto(f.intrinsics(), workspace.robot.camera, "sensor_frame.intrinsics");
  if (!intrinsics.ok()) return intrinsics.status();
  if (f.has_depth()) {
    if (f.has_cloud()) {
      return absl::InvalidArgumentError("sensor_frame sets both cloud and depth; set one of them");
    }
    auto cloud = DepthFromProto(f.depth(), *intrinsics, cloud_limits);
    if (!cloud.ok()) return cloud.status();
    out.frame.cloud = *std::move(cloud);
  } else {
    auto cloud = FromProto(f.cloud(), cloud_limits);
    if (!cloud.ok()) return cloud.status();
    out.frame.cloud = *std::move(cloud);
    // A driver's raw millimetres become metres (cloud_normalize.h says how it is told).
    if (const double scale = perception::CloudUnitScale(out.frame.cloud); scale != 1.0) {
      perception::ScaleCloud(&out.frame.cloud, scale);
    }
  }
  if (!out.frame.cloud.organized()) {
    // Points without the image grid (stereo, laser, a PCD file): projected onto the grid of
    // the frame's intrinsics (the robot model's camera when the frame names none), which is
    // then as large as an organized cloud may be.
    const world::Intrinsics& grid = *intrinsics;
    const std::uint64_t pixels =
        static_cast<std::uint64_t>(std::max(grid.width, 0)) * std::max(grid.height, 0);
    if (grid.width <= 0 || grid.height <= 0 || pixels > cloud_limits.max_points) {
      return absl::InvalidArgumentError(fmt::format(
          "sensor_frame.intrinsics: a {}x{} image grid for the unorganized cloud, must have "
          "between 1 and {} pixels",
          f.intrinsics().width(), f.intrinsics().height(), cloud_limits.max_points));
    }
    auto organized = perception::OrganizeOnImageGrid(out.frame.cloud, *intrinsics);
    if (!organized.ok()) {
      return absl::InvalidArgumentError(
          fmt::format("sensor_frame.cloud: {}", std::string(organized.status().message())));
    }
    out.frame.cloud = *std::move(organized);
  }
  if (f.has_image()) {
    auto image = ImageFromProto(f.image(), image_limits);
    if (!image.ok()) {
      return absl::InvalidArgumentError(
          fmt::format("sensor_frame.{}", std::string(image.status().message())));
    }
    if (image->width != static_cast<int>(out.frame.cloud.width) ||
        image->height != static_cast<int>(out.frame.cloud.height)) {
      return absl::InvalidArgumentError(
          fmt::format("sensor_frame.image is {}x{} but the organized cloud is {}x{}", image->width,
                      image->height, out.frame.cloud.width, out.frame.cloud.height));
    }
    out.frame.image = *std::move(image);
  }
  const world::Intrinsics& in = *intrinsics;
  if (in.width != static_cast<int>(out.frame.cloud.width) ||
      in.height != static_cast<int>(out.frame.cloud.height)) {
    return absl::InvalidArgumentError(
        fmt::format("sensor_frame.intrinsics are {}x{} but the cloud is {}x{}", in.width, in.height,
                    out.frame.cloud.width, out.frame.cloud.height));
  }
  out.frame.intrinsics = in;
  if (!f.has_camera_pose() || !IsFinite(f.camera_pose())) {
    return absl::InvalidArgumentError("sensor_frame.camera_pose is required and must be finite");
  }
  const v1::Quaternion& q = f.camera_pose().orientation();
  const Eigen::Quaterniond rotation(q.w(), q.x(), q.y(), q.z());
  if (std::abs(rotation.norm() - 1.0) > 1e-3) {
    return absl::InvalidArgumentError(fmt::format(
        "sensor_frame.camera_pose.orientation has norm {:.4f}, must be a unit quaternion",
        rotation.norm()));
  }
  const v1::Vector3& t = f.camera_pose().position();
  out.frame.camera_in_base = Eigen::Isometry3d::Identity();
  out.frame.camera_in_base.translate(Eigen::Vector3d(t.x(), t.y(), t.z()));
  out.frame.camera_in_base.rotate(rotation.normalized());
  const v1::Pose2D& b = observation.robot().base_pose();
  out.frame.base_estimate = {b.x(), b.y(), b.yaw()};
  return out;
}

}  // namespace ferret::server
