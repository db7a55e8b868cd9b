#include "client/sensor_frame_packing.h"

#include <cstring>
#include <vector>

#include <gtest/gtest.h>

namespace ferret::client {
namespace {

std::vector<Eigen::Vector3f> Points(int n) {
  std::vector<Eigen::Vector3f> pts;
  pts.reserve(n);
  for (int i = 0; i < n; ++i) pts.emplace_back(0.5f * i, -1.0f * i, 2.0f + i);
  return pts;
}

TEST(SensorFramePackingTest, XyzIsTwelveBytesPerPoint) {
  for (int n : {1, 7, 640 * 480}) {
    const auto cloud = PackXyz(Points(n));
    EXPECT_EQ(cloud.encoding(), ferret::v1::PointCloud::ENCODING_XYZ_F32);
    EXPECT_EQ(cloud.data().size(), 12u * static_cast<unsigned>(n));
    EXPECT_EQ(cloud.width(), 0u);
    EXPECT_EQ(cloud.height(), 0u);
  }
}

TEST(SensorFramePackingTest, XyzRgbIsSixteenBytesPerPoint) {
  const auto pts = Points(5);
  const std::vector<std::uint32_t> rgb(5, 0x123456u);
  const auto cloud = PackXyzRgb(pts, rgb);
  EXPECT_EQ(cloud.encoding(), ferret::v1::PointCloud::ENCODING_XYZRGB_F32);
  EXPECT_EQ(cloud.data().size(), 16u * 5);
  std::uint32_t packed;
  std::memcpy(&packed, cloud.data().data() + 12, 4);
  EXPECT_EQ(packed, 0x123456u);
}

TEST(SensorFramePackingTest, BytesAreLittleEndianFloatsInOrder) {
  const auto cloud = PackXyz(Points(2));
  float v[6];
  ASSERT_EQ(cloud.data().size(), sizeof v);
  std::memcpy(v, cloud.data().data(), sizeof v);
  EXPECT_EQ(v[0], 0.0f);
  EXPECT_EQ(v[2], 2.0f);
  EXPECT_EQ(v[3], 0.5f);
  EXPECT_EQ(v[4], -1.0f);
  EXPECT_EQ(v[5], 3.0f);
}

TEST(SensorFramePackingTest, OrganizedShapeIsKeptAndMismatchRefused) {
  const auto ok = PackXyzOrganized(Points(12), 4, 3);
  EXPECT_EQ(ok.width(), 4u);
  EXPECT_EQ(ok.height(), 3u);
  EXPECT_EQ(ok.data().size(), 12u * 12);
  const auto bad = PackXyzOrganized(Points(12), 5, 3);
  EXPECT_TRUE(bad.data().empty());
  EXPECT_EQ(bad.encoding(), ferret::v1::PointCloud::ENCODING_UNSPECIFIED);
}

TEST(SensorFramePackingTest, FlatFloatsPackAsTheSamePointsDo) {
  const auto pts = Points(12);
  std::vector<float> flat;
  for (const auto& p : pts) flat.insert(flat.end(), {p.x(), p.y(), p.z()});
  EXPECT_EQ(PackXyzFloats(flat, 4, 3).SerializeAsString(),
            PackXyzOrganized(pts, 4, 3).SerializeAsString());
  EXPECT_EQ(PackXyzFloats(flat, 0, 0).SerializeAsString(), PackXyz(pts).SerializeAsString());
  EXPECT_TRUE(PackXyzFloats(flat, 5, 3).data().empty());  // 15 cells, 12 points
  EXPECT_TRUE(PackXyzFloats(flat, 4, 0).data().empty());  // half a shape
  flat.pop_back();
  EXPECT_TRUE(PackXyzFloats(flat, 0, 0).data().empty());  // not whole points
}

TEST(SensorFramePackingTest, ColourCountMismatchIsRefused) {
  const std::vector<std::uint32_t> rgb(3, 0u);
  EXPECT_TRUE(PackXyzRgb(Points(4), rgb).data().empty());
}

}  // namespace
}  // namespace ferret::client
