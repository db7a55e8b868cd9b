#include "perception/cloud_normalize.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace ferret::perception {
namespace {

world::Intrinsics SmallCamera() {
  world::Intrinsics in;
  in.width = 8;
  in.height = 6;
  in.fx = in.fy = 10.0;
  in.cx = 3.5;
  in.cy = 2.5;
  return in;
}

TEST(CloudNormalizeTest, MillimetresAreToldFromMetresByTheirDepth) {
  PointCloud metres;
  metres.points = {{0.1F, 0.0F, 0.8F}, {0.0F, 0.1F, 1.2F}, {0.0F, 0.0F, 3.5F}};
  EXPECT_EQ(CloudUnitScale(metres), 1.0);
  PointCloud mm = metres;
  ScaleCloud(&mm, 1000.0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  mm.points.emplace_back(nan, nan, nan);  // invalid points do not count
  EXPECT_EQ(CloudUnitScale(mm), 0.001);
  ScaleCloud(&mm, CloudUnitScale(mm));
  EXPECT_NEAR(mm.points[1].z(), 1.2F, 1e-6);
  EXPECT_EQ(CloudUnitScale(PointCloud{}), 1.0);
}

TEST(CloudNormalizeTest, PointsLandOnTheirPixelTheNearestKept) {
  PointCloud cloud;
  // Pixel (u, v) = (fx x / z + cx, fy y / z + cy): (5, 3) for both of the first two points.
  cloud.points = {{0.15F, 0.05F, 1.0F},    // (5, 3)
                  {0.30F, 0.10F, 2.0F},    // (5, 3) too, farther: hidden
                  {-0.35F, -0.25F, 1.0F},  // (0, 0)
                  {0.0F, 0.0F, -1.0F},     // behind the camera
                  {5.0F, 0.0F, 1.0F}};     // right of the image
  cloud.rgb = {1, 2, 3, 4, 5};
  std::size_t dropped = 0;
  auto out = OrganizeOnImageGrid(cloud, SmallCamera(), &dropped);
  ASSERT_TRUE(out.ok()) << out.status();
  ASSERT_TRUE(out->organized());
  EXPECT_EQ(out->width, 8u);
  EXPECT_EQ(out->height, 6u);
  EXPECT_EQ(out->CountValid(), 2u);
  EXPECT_EQ(dropped, 3u);
  EXPECT_FLOAT_EQ(out->points[3 * 8 + 5].z(), 1.0F);
  EXPECT_EQ(out->rgb[3 * 8 + 5], 1u);
  EXPECT_FLOAT_EQ(out->points[0].x(), -0.35F);
  EXPECT_EQ(out->rgb[0], 3u);
  EXPECT_TRUE(std::isnan(out->points[1].z()));
  // The nearer point wins whichever comes first.
  std::swap(cloud.points[0], cloud.points[1]);
  std::swap(cloud.rgb[0], cloud.rgb[1]);
  out = OrganizeOnImageGrid(cloud, SmallCamera());
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(out->rgb[3 * 8 + 5], 1u);
}

TEST(CloudNormalizeTest, ACloudThatMissesTheImageIsRefusedWithWhy) {
  PointCloud cloud;
  cloud.points = {{0.0F, 0.0F, -2.0F}, {9.0F, 9.0F, 1.0F}};
  auto out = OrganizeOnImageGrid(cloud, SmallCamera());
  ASSERT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(out.status().message().find("optical frame"), std::string::npos) << out.status();
}

}  // namespace
}  // namespace ferret::perception
