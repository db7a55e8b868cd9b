// Depth images on the wire (ferret.v1.DepthImage): back-projected into the organized cloud the
// pipeline takes, and every malformed one refused with the field named.
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "client/sensor_frame_packing.h"
#include "perception/depth_image.h"
#include "server/convert/sensor_frame_convert.h"
#include "sim/render/scene_renderer.h"
#include "sim/scene_yaml.h"

namespace ferret::server {
namespace {

world::Intrinsics Small(int width, int height) {
  world::Intrinsics in;
  in.width = width;
  in.height = height;
  in.fx = 50.0;
  in.fy = 60.0;
  in.cx = (width - 1) / 2.0;
  in.cy = (height - 1) / 2.0;
  return in;
}

v1::DepthImage Raw16(const std::vector<std::uint16_t>& mm, int width, int height) {
  v1::DepthImage d;
  d.set_encoding(v1::DepthImage::ENCODING_MONO16_MM);
  d.set_width(static_cast<std::uint32_t>(width));
  d.set_height(static_cast<std::uint32_t>(height));
  d.mutable_data()->assign(reinterpret_cast<const char*>(mm.data()), mm.size() * 2);
  return d;
}

TEST(DepthImageConvertTest, PixelsBecomeThePinholePointsAndMissingReadingsNaN) {
  const world::Intrinsics in = Small(4, 3);
  std::vector<std::uint16_t> mm(12, 1500);
  mm[5] = 0;  // no reading
  auto cloud = DepthFromProto(Raw16(mm, 4, 3), in, {});
  ASSERT_TRUE(cloud.ok()) << cloud.status();
  EXPECT_EQ(cloud->width, 4u);
  EXPECT_EQ(cloud->height, 3u);
  ASSERT_EQ(cloud->points.size(), 12u);
  // Pixel (u = 3, v = 0): x = (3 - 1.5) * 1.5 / 50, y = (0 - 1) * 1.5 / 60.
  EXPECT_FLOAT_EQ(cloud->points[3].x(), 0.045f);
  EXPECT_FLOAT_EQ(cloud->points[3].y(), -0.025f);
  EXPECT_FLOAT_EQ(cloud->points[3].z(), 1.5f);
  EXPECT_TRUE(std::isnan(cloud->points[5].z()));
  EXPECT_EQ(cloud->CountValid(), 11u);

  // The same in float32 metres, with NaN for the missing reading.
  std::vector<float> m(12, 1.5f);
  m[5] = std::nanf("");
  v1::DepthImage f;
  f.set_encoding(v1::DepthImage::ENCODING_F32_M);
  f.set_width(4);
  f.set_height(3);
  f.mutable_data()->assign(reinterpret_cast<const char*>(m.data()), m.size() * 4);
  auto from_float = DepthFromProto(f, in, {});
  ASSERT_TRUE(from_float.ok()) << from_float.status();
  for (std::size_t i = 0; i < 12; ++i) {
    if (i == 5) {
      EXPECT_TRUE(std::isnan(from_float->points[i].x()));
    } else {
      EXPECT_EQ(from_float->points[i], cloud->points[i]) << i;
    }
  }
}

TEST(DepthImageConvertTest, ARenderedFrameSentAsDepthGivesItsCloudToTheMillimetre) {
  // A rendered 640x480 frame of a suite scene, as the simulated robot sends it either way.
  auto scene = sim::LoadSceneFile(std::string(FERRET_SOURCE_DIR) + "/scenes/table_8.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status();
  auto renderer = sim::SceneRenderer::Create(*scene, {});
  ASSERT_TRUE(renderer.ok()) << renderer.status();
  const world::Camera camera = scene->workspace.CameraAt({0, 0, 0});
  const std::vector<bool> present(scene->objects.size(), true);
  world::Rng rng(3);
  const sim::RenderedFrame frame = (*renderer)->Render(camera, present, &rng);
  const world::Intrinsics& in = camera.intrinsics();
  ASSERT_EQ(frame.cloud.width, static_cast<std::uint32_t>(in.width));

  const v1::DepthImage raw =
      client::PackDepthMono16(frame.cloud.points, frame.cloud.width, frame.cloud.height);
  EXPECT_EQ(raw.data().size(), frame.cloud.points.size() * 2);
  v1::DepthImage png;
  png.set_encoding(v1::DepthImage::ENCODING_PNG16_MM);
  png.set_data(perception::EncodeDepthPng16(frame.cloud));
  ASSERT_FALSE(png.data().empty());
  EXPECT_LT(png.data().size(), raw.data().size());

  for (const v1::DepthImage* wire : std::vector<const v1::DepthImage*>{&raw, &png}) {
    auto cloud = DepthFromProto(*wire, in, {});
    ASSERT_TRUE(cloud.ok()) << cloud.status();
    ASSERT_EQ(cloud->points.size(), frame.cloud.points.size());
    std::size_t valid = 0;
    for (std::size_t i = 0; i < cloud->points.size(); ++i) {
      const Eigen::Vector3f& a = frame.cloud.points[i];
      const Eigen::Vector3f& b = cloud->points[i];
      ASSERT_EQ(std::isfinite(a.z()), std::isfinite(b.z())) << "pixel " << i;
      if (!std::isfinite(a.z())) continue;
      ++valid;
      // Depth to the millimetre; x and y follow it along the pixel's ray.
      ASSERT_LE((a - b).norm(), 1e-3f * (1.0f + a.norm())) << "pixel " << i;
    }
    EXPECT_GT(valid, cloud->points.size() / 2);
  }
}

TEST(DepthImageConvertTest, MalformedDepthImagesAreRefusedNamingTheField) {
  const world::Intrinsics in = Small(4, 3);
  const std::vector<std::uint16_t> mm(12, 1000);
  auto expect_refused = [&](const v1::DepthImage& d, absl::StatusCode code, const char* says,
                            const world::Intrinsics& intrinsics) {
    const auto r = DepthFromProto(d, intrinsics, {});
    ASSERT_FALSE(r.ok()) << says;
    EXPECT_EQ(r.status().code(), code) << r.status();
    const std::string message(r.status().message());
    EXPECT_NE(message.find("sensor_frame.depth"), std::string::npos) << message;
    EXPECT_NE(message.find(says), std::string::npos) << message;
  };
  v1::DepthImage short_data = Raw16(mm, 4, 3);
  short_data.mutable_data()->pop_back();
  expect_refused(short_data, absl::StatusCode::kInvalidArgument, "needs 24 bytes, got 23", in);
  v1::DepthImage unknown = Raw16(mm, 4, 3);
  unknown.set_encoding(v1::DepthImage::ENCODING_UNSPECIFIED);
  expect_refused(unknown, absl::StatusCode::kInvalidArgument, "unknown or unspecified", in);
  expect_refused(Raw16(mm, 4, 3), absl::StatusCode::kInvalidArgument, "but the intrinsics are 5x3",
                 Small(5, 3));
  expect_refused(Raw16(std::vector<std::uint16_t>(12, 0), 4, 3), absl::StatusCode::kInvalidArgument,
                 "valid", in);
  v1::DepthImage huge = Raw16(mm, 4, 3);
  huge.set_width(100000);
  huge.set_height(100000);
  expect_refused(huge, absl::StatusCode::kResourceExhausted, "pixels, at most", in);
  v1::DepthImage not_png = Raw16(mm, 4, 3);
  not_png.set_encoding(v1::DepthImage::ENCODING_PNG16_MM);
  expect_refused(not_png, absl::StatusCode::kInvalidArgument, "is not a PNG file", in);

  // An 8-bit PNG (a colour or mono image sent as depth) is refused before it is decoded.
  perception::PointCloud cloud;
  cloud.width = 4;
  cloud.height = 3;
  cloud.points.assign(12, Eigen::Vector3f(0.0f, 0.0f, 1.0f));
  std::string png = perception::EncodeDepthPng16(cloud);
  ASSERT_GT(png.size(), 26u);
  png[24] = 8;
  v1::DepthImage eight_bit;
  eight_bit.set_encoding(v1::DepthImage::ENCODING_PNG16_MM);
  eight_bit.set_data(png);
  expect_refused(eight_bit, absl::StatusCode::kInvalidArgument, "must be 16-bit greyscale", in);
}

}  // namespace
}  // namespace ferret::server
