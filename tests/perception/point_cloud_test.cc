#include "perception/point_cloud.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace ferret::perception {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

TEST(PointCloudTest, DefaultLimitsValidate) { EXPECT_TRUE(CloudLimits{}.Validate().ok()); }

TEST(PointCloudTest, BadLimitsNameTheField) {
  CloudLimits limits;
  limits.max_points = 0;
  EXPECT_EQ(limits.Validate().message(), "CloudLimits::max_points = 0, must be >= 1");
}

TEST(PointCloudTest, EmptyAndAllNaNCloudsAreInvalid) {
  PointCloud empty;
  EXPECT_EQ(empty.Validate({}).code(), absl::StatusCode::kInvalidArgument);
  PointCloud nans;
  nans.points.assign(10, Eigen::Vector3f(kNaN, kNaN, kNaN));
  const absl::Status s = nans.Validate({});
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("0 valid"), std::string::npos) << s;
}

TEST(PointCloudTest, OversizedCloudIsResourceExhausted) {
  PointCloud cloud;
  cloud.points.assign(11, Eigen::Vector3f(0, 0, 1));
  CloudLimits limits;
  limits.max_points = 10;
  EXPECT_EQ(cloud.Validate(limits).code(), absl::StatusCode::kResourceExhausted);
}

TEST(PointCloudTest, OrganizedShapeMustMatch) {
  PointCloud cloud;
  cloud.points.assign(12, Eigen::Vector3f(0, 0, 1));
  cloud.width = 4;
  cloud.height = 3;
  EXPECT_TRUE(cloud.Validate({}).ok());
  cloud.height = 4;
  EXPECT_EQ(cloud.Validate({}).code(), absl::StatusCode::kInvalidArgument);
  cloud.height = 0;
  EXPECT_EQ(cloud.Validate({}).code(), absl::StatusCode::kInvalidArgument);
}

TEST(PointCloudTest, ColourCountMustMatch) {
  PointCloud cloud;
  cloud.points.assign(3, Eigen::Vector3f(0, 0, 1));
  cloud.rgb.assign(2, 0xFF0000u);
  EXPECT_EQ(cloud.Validate({}).code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ferret::perception

#include "perception/pcl_bridge.h"

namespace ferret::perception {
namespace {

TEST(PclBridgeTest, RoundTripKeepsPointsColoursShapeAndDensity) {
  PointCloud cloud;
  cloud.width = 3;
  cloud.height = 2;
  for (int i = 0; i < 6; ++i) {
    cloud.points.emplace_back(0.1f * i, -0.2f * i, 1.0f + i);
    cloud.rgb.push_back(0x102030u + static_cast<std::uint32_t>(i));
  }
  cloud.points[4] = Eigen::Vector3f(kNaN, kNaN, kNaN);
  const auto pcl_cloud = ToPcl(cloud);
  EXPECT_EQ(pcl_cloud.width, 3u);
  EXPECT_EQ(pcl_cloud.height, 2u);
  EXPECT_FALSE(pcl_cloud.is_dense);
  EXPECT_EQ(pcl_cloud[5].z, 6.0f);
  EXPECT_EQ(pcl_cloud[1].rgba & 0x00FFFFFFu, 0x102031u);
  const PointCloud back = FromPcl(pcl_cloud);
  EXPECT_EQ(back.width, 3u);
  EXPECT_EQ(back.height, 2u);
  ASSERT_EQ(back.points.size(), 6u);
  EXPECT_EQ(back.points[5], cloud.points[5]);
  EXPECT_TRUE(std::isnan(back.points[4].x()));
  EXPECT_EQ(back.rgb, cloud.rgb);
  EXPECT_EQ(back.CountValid(), 5u);
}

}  // namespace
}  // namespace ferret::perception
