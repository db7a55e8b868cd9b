#include "perception/point_cloud.h"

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
