#include "server/session/observation_packing.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include <gtest/gtest.h>

namespace ferret::server {
namespace {

// A 640x480 organized cloud of a tilted plane with a box on it, a hole of NaNs, and an RGB8
// image of the same size: what a depth camera sends.
v1::Observation DepthFrame(bool with_image) {
  v1::Observation o;
  o.mutable_robot()->set_last_action_id(3);
  v1::SensorFrame* f = o.mutable_sensor_frame();
  f->set_stamp(12.5);
  f->mutable_camera_pose()->mutable_orientation()->set_w(1.0);
  v1::PointCloud* c = f->mutable_cloud();
  c->set_encoding(v1::PointCloud::ENCODING_XYZ_F32);
  c->set_width(640);
  c->set_height(480);
  constexpr std::size_t kWidth = 640, kHeight = 480;
  std::string data(kWidth * kHeight * 12, '\0');
  std::string rgb(kWidth * kHeight * 3, '\0');
  for (std::size_t v = 0; v < kHeight; ++v) {
    for (std::size_t u = 0; u < kWidth; ++u) {
      const auto fu = static_cast<float>(u), fv = static_cast<float>(v);
      const float z = (u > 300 && u < 380 && v > 200 && v < 260) ? 0.9f : 1.2f + 0.001f * fv;
      float xyz[3] = {(fu - 320.0f) * z / 525.0f, (fv - 240.0f) * z / 525.0f, z};
      if (u < 20 && v < 30) xyz[0] = xyz[1] = xyz[2] = std::numeric_limits<float>::quiet_NaN();
      const std::size_t i = v * kWidth + u;
      std::memcpy(&data[i * 12], xyz, sizeof(xyz));
      rgb[i * 3] = static_cast<char>(z > 1.0f ? 200 : 40);
      rgb[i * 3 + 1] = static_cast<char>(u / 4);
    }
  }
  c->set_data(data);
  if (with_image) {
    v1::Image* i = f->mutable_image();
    i->set_encoding(v1::Image::ENCODING_RGB8);
    i->set_width(640);
    i->set_height(480);
    i->set_data(rgb);
  }
  return o;
}

TEST(ObservationPackingTest, AFrameComesBackByteForByteInLessThanHalfItsSize) {
  for (bool with_image : {true, false}) {
    const v1::Observation frame = DepthFrame(with_image);
    const std::string packed = PackObservation(frame);
    auto back = UnpackObservation(packed);
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(back->SerializeAsString(), frame.SerializeAsString());
    EXPECT_EQ(back->sensor_frame().has_image(), with_image);
    EXPECT_LT(packed.size(), frame.ByteSizeLong() / 2) << with_image;
  }
}

// The frame's other fields come back as they were sent: those set, and only those.
TEST(ObservationPackingTest, AFrameComesBackWithTheFieldsItHadAndNoOthers) {
  v1::Observation frame = DepthFrame(false);
  frame.clear_robot();
  frame.mutable_sensor_frame()->clear_camera_pose();
  frame.mutable_sensor_frame()->mutable_intrinsics()->set_fx(525.0);
  // A cloud whose bytes are not whole words (refused later by the conversion, stored as sent).
  frame.mutable_sensor_frame()->mutable_cloud()->mutable_data()->append("xyz");
  auto back = UnpackObservation(PackObservation(frame));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->SerializeAsString(), frame.SerializeAsString());
  EXPECT_FALSE(back->has_robot());
  EXPECT_FALSE(back->sensor_frame().has_camera_pose());
  EXPECT_FALSE(back->sensor_frame().has_depth());
  EXPECT_FALSE(back->sensor_frame().has_image());
  EXPECT_EQ(back->sensor_frame().intrinsics().fx(), 525.0);
}

TEST(ObservationPackingTest, AFrameSentAsADepthImageComesBackAsItWasSent) {
  // The same frame with its geometry as a depth image (raw millimetres, then a PNG): unpacked,
  // it has the depth image and no cloud, as the robot sent it.
  const v1::Observation cloud_frame = DepthFrame(true);
  const std::string& xyz = cloud_frame.sensor_frame().cloud().data();
  constexpr std::size_t kPixels = std::size_t{640} * 480;
  std::string mm(kPixels * 2, '\0');
  for (std::size_t i = 0; i < kPixels; ++i) {
    float z = 0.0f;
    std::memcpy(&z, xyz.data() + 12 * i + 8, sizeof(z));
    const auto d = static_cast<std::uint16_t>(std::isfinite(z) ? std::lround(z * 1000.0f) : 0);
    std::memcpy(&mm[2 * i], &d, sizeof(d));
  }
  for (const auto encoding :
       {v1::DepthImage::ENCODING_MONO16_MM, v1::DepthImage::ENCODING_PNG16_MM}) {
    v1::Observation frame = cloud_frame;
    v1::SensorFrame* f = frame.mutable_sensor_frame();
    f->clear_cloud();
    v1::DepthImage* d = f->mutable_depth();
    d->set_encoding(encoding);
    d->set_width(640);
    d->set_height(480);
    d->set_data(mm);  // as the packing sees it, a PNG's bytes are opaque
    const std::string packed = PackObservation(frame);
    auto back = UnpackObservation(packed);
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_FALSE(back->sensor_frame().has_cloud());
    EXPECT_TRUE(back->sensor_frame().has_depth());
    EXPECT_EQ(back->SerializeAsString(), frame.SerializeAsString());
    if (encoding == v1::DepthImage::ENCODING_MONO16_MM) {
      EXPECT_LT(packed.size(), frame.ByteSizeLong() / 2);
    }
  }
}

TEST(ObservationPackingTest, MeasurementsAndEncodedImagesArePackedAsTheyAre) {
  v1::Observation measured;
  measured.mutable_robot()->set_last_action_id(9);
  measured.mutable_measurements()->add_objects()->set_detection_probability(0.25);
  auto back = UnpackObservation(PackObservation(measured));
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->SerializeAsString(), measured.SerializeAsString());

  v1::Observation png = DepthFrame(true);
  png.mutable_sensor_frame()->mutable_image()->set_encoding(v1::Image::ENCODING_PNG);
  png.mutable_sensor_frame()->mutable_image()->set_data("\x89PNG not really");
  auto png_back = UnpackObservation(PackObservation(png));
  ASSERT_TRUE(png_back.ok());
  EXPECT_EQ(png_back->SerializeAsString(), png.SerializeAsString());

  // A cloud whose size is no multiple of four bytes (refused later, by conversion) survives too.
  v1::Observation odd = DepthFrame(false);
  odd.mutable_sensor_frame()->mutable_cloud()->mutable_data()->append("xyz");
  auto odd_back = UnpackObservation(PackObservation(odd));
  ASSERT_TRUE(odd_back.ok());
  EXPECT_EQ(odd_back->SerializeAsString(), odd.SerializeAsString());
}

TEST(ObservationPackingTest, DamagedBytesAreDataLoss) {
  const std::string packed = PackObservation(DepthFrame(true));
  std::string flipped = packed;
  flipped[flipped.size() / 2] ^= 0x5a;
  for (const std::string& bad :
       {std::string(), std::string("\x07", 1), packed.substr(0, packed.size() - 1), packed + "x",
        packed.substr(0, 40)}) {
    EXPECT_EQ(UnpackObservation(bad).status().code(), absl::StatusCode::kDataLoss);
  }
  // A flipped byte inside the compressed cloud is caught by zstd or leaves a wrong cloud;
  // either way nothing crashes.
  (void)UnpackObservation(flipped);
}

}  // namespace
}  // namespace ferret::server
