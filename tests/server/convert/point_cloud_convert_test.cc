#include "server/convert/point_cloud_convert.h"

#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "client/sensor_frame_packing.h"

namespace ferret::server {
namespace {

std::vector<Eigen::Vector3f> Points(int n) {
  std::vector<Eigen::Vector3f> pts;
  pts.reserve(n);
  for (int i = 0; i < n; ++i) pts.emplace_back(0.1f * i, 0.2f, 1.0f + 0.01f * i);
  return pts;
}

TEST(PointCloudConvertTest, PackedCloudComesBackExactly) {
  const auto pts = Points(640);
  const std::vector<std::uint32_t> rgb(640, 0x00A0B0C0u);
  const auto wire = client::PackXyzRgb(pts, rgb, 32, 20);
  auto cloud = FromProto(wire, {});
  ASSERT_TRUE(cloud.ok()) << cloud.status();
  EXPECT_EQ(cloud->width, 32u);
  EXPECT_EQ(cloud->height, 20u);
  ASSERT_EQ(cloud->points.size(), pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) EXPECT_EQ(cloud->points[i], pts[i]);
  EXPECT_EQ(cloud->rgb[7], 0x00A0B0C0u);
}

TEST(PointCloudConvertTest, MalformedCloudsAreInvalidArgument) {
  auto wire = client::PackXyz(Points(3));
  wire.mutable_data()->pop_back();  // 35 bytes: not a multiple of 12
  EXPECT_EQ(FromProto(wire, {}).status().code(), absl::StatusCode::kInvalidArgument);

  auto unknown = client::PackXyz(Points(3));
  unknown.set_encoding(ferret::v1::PointCloud::ENCODING_UNSPECIFIED);
  EXPECT_EQ(FromProto(unknown, {}).status().code(), absl::StatusCode::kInvalidArgument);

  ferret::v1::PointCloud empty;
  empty.set_encoding(ferret::v1::PointCloud::ENCODING_XYZ_F32);
  EXPECT_EQ(FromProto(empty, {}).status().code(), absl::StatusCode::kInvalidArgument);

  auto shape = client::PackXyz(Points(12));
  shape.set_width(5);
  shape.set_height(3);
  EXPECT_EQ(FromProto(shape, {}).status().code(), absl::StatusCode::kInvalidArgument);

  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Eigen::Vector3f> nans(4, Eigen::Vector3f(nan, nan, nan));
  EXPECT_EQ(FromProto(client::PackXyz(nans), {}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(PointCloudConvertTest, OversizedCloudIsResourceExhausted) {
  perception::CloudLimits limits;
  limits.max_points = 100;
  const auto status = FromProto(client::PackXyz(Points(101)), limits).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(status.message().find("limit of 100"), std::string::npos) << status;
}

}  // namespace
}  // namespace ferret::server
