// The ROS 1 adapter's conversions, without a master: what a robot's drivers publish reads into
// the capture the bridge sends, and what the bridge publishes reads back as what it planned.
#include "client/ros/adapter/ros_convert.h"

#include <cmath>
#include <cstring>

#include <gtest/gtest.h>
#include <sensor_msgs/image_encodings.h>

#include "client/ros/adapter/belief_markers.h"
#include "client/ros/adapter/bridge_node.h"

namespace ferret::client::ros_bridge {
namespace {

SensorCapture SmallCapture() {
  SensorCapture c;
  c.width = 3;
  c.height = 2;
  for (int i = 0; i < 6; ++i) {
    c.xyz.insert(c.xyz.end(), {0.1f * static_cast<float>(i), -0.2f, 1.0f + static_cast<float>(i)});
  }
  c.xyz[3 * 4 + 0] = NAN;  // a hole
  c.xyz[3 * 4 + 1] = NAN;
  c.xyz[3 * 4 + 2] = NAN;
  c.camera = {3, 2, 525, 525, 1, 0.5};
  for (int i = 0; i < 18; ++i) c.bgr.push_back(static_cast<std::uint8_t>(10 * i));
  return c;
}

void ExpectSamePoints(const std::vector<float>& a, const std::vector<float>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::isnan(a[i])) {
      EXPECT_TRUE(std::isnan(b[i])) << i;
    } else {
      EXPECT_EQ(a[i], b[i]) << i;
    }
  }
}

TEST(RosConvertTest, APublishedCloudReadsBackAsTheSameOrganizedPoints) {
  const SensorCapture c = SmallCapture();
  SensorCapture read;
  ASSERT_EQ(ReadCloud(ToCloudMessage(c, "cam", ros::Time(5)), &read), "");
  EXPECT_EQ(read.width, 3u);
  EXPECT_EQ(read.height, 2u);
  ExpectSamePoints(read.xyz, c.xyz);
}

// A driver's XYZRGB cloud (32-byte points, x y z at 0 4 8, rgb at 16), big-endian for good
// measure: the bridge takes x, y, z wherever the fields say they are.
TEST(RosConvertTest, AnyPointLayoutAndByteOrderIsRead) {
  sensor_msgs::PointCloud2 m;
  m.width = 2;
  m.height = 1;
  m.point_step = 32;
  m.row_step = 64;
  m.is_bigendian = true;
  const char* names[4] = {"x", "y", "z", "rgb"};
  const std::uint32_t offsets[4] = {0, 4, 8, 16};
  for (int k = 0; k < 4; ++k) {
    sensor_msgs::PointField f;
    f.name = names[k];
    f.offset = offsets[k];
    f.datatype = sensor_msgs::PointField::FLOAT32;
    f.count = 1;
    m.fields.push_back(f);
  }
  m.data.assign(64, 0);
  const float values[6] = {1.5f, -2.0f, 3.25f, 0.0f, 7.0f, INFINITY};
  for (int p = 0; p < 2; ++p) {
    for (int k = 0; k < 3; ++k) {
      std::uint8_t b[4];
      std::memcpy(b, &values[3 * p + k], 4);
      for (int j = 0; j < 4; ++j) m.data[32 * p + 4 * k + j] = b[3 - j];
    }
  }
  SensorCapture read;
  ASSERT_EQ(ReadCloud(m, &read), "");
  EXPECT_EQ(read.width, 0u);  // one row: unorganized
  ASSERT_EQ(read.xyz.size(), 6u);
  EXPECT_EQ(read.xyz[0], 1.5f);
  EXPECT_EQ(read.xyz[2], 3.25f);
  EXPECT_EQ(read.xyz[4], 7.0f);
  EXPECT_TRUE(std::isnan(read.xyz[5]));  // infinite: no point
}

TEST(RosConvertTest, ACloudWithoutFloatXyzOrWithTooFewBytesIsRefused) {
  sensor_msgs::PointCloud2 m = ToCloudMessage(SmallCapture(), "cam", ros::Time(5));
  SensorCapture read;
  sensor_msgs::PointCloud2 short_data = m;
  short_data.data.resize(m.data.size() - 1);
  EXPECT_NE(ReadCloud(short_data, &read).find("shorter"), std::string::npos);
  sensor_msgs::PointCloud2 doubles = m;
  doubles.fields[2].datatype = sensor_msgs::PointField::FLOAT64;
  EXPECT_NE(ReadCloud(doubles, &read).find("FLOAT32"), std::string::npos);
  sensor_msgs::PointCloud2 no_z = m;
  no_z.fields.pop_back();
  EXPECT_NE(ReadCloud(no_z, &read), "");
  // A header whose sizes overflow the arithmetic, over a few bytes of data: refused, nothing
  // allocated for it.
  sensor_msgs::PointCloud2 huge = m;
  huge.width = 0xFFFFFFFFu;
  huge.height = 0xFFFFFFFFu;
  huge.row_step = 0xFFFFFFFFu;
  huge.point_step = 0xFFFFFFFFu;
  EXPECT_NE(ReadCloud(huge, &read).find("more than"), std::string::npos);
  sensor_msgs::PointCloud2 no_columns = m;  // rows of nothing: an empty cloud, no reads
  no_columns.width = 0;
  no_columns.row_step = 1u << 30;
  no_columns.data.clear();
  ASSERT_EQ(ReadCloud(no_columns, &read), "");
  EXPECT_TRUE(read.xyz.empty());
  sensor_msgs::PointCloud2 far_field = m;
  far_field.fields[0].offset = 0xFFFFFFFEu;  // offset + 4 wraps in 32 bits
  EXPECT_NE(ReadCloud(far_field, &read).find("point_step"), std::string::npos);
}

// A depth camera's image goes to the server as the driver published it (the server
// back-projects it), not as the cloud it stands for.
TEST(RosConvertTest, DepthInMillimetresOrMetresIsForwardedAsItIs) {
  const CameraModel k{2, 2, 100, 100, 0.5, 0.5};
  sensor_msgs::Image mm;
  mm.width = 2;
  mm.height = 2;
  mm.encoding = sensor_msgs::image_encodings::TYPE_16UC1;
  mm.step = 6;  // rows padded by 2 bytes: the padding is not forwarded
  const std::uint16_t d16[6] = {1000, 0, 0xFFFF, 2000, 1500, 0xFFFF};
  mm.data.resize(12);
  std::memcpy(mm.data.data(), d16, 12);
  sensor_msgs::Image m = mm;
  m.encoding = sensor_msgs::image_encodings::TYPE_32FC1;
  m.step = 8;
  const float d32[4] = {1.0f, 0.0f, 2.0f, 1.5f};
  m.data.resize(16);
  std::memcpy(m.data.data(), d32, 16);
  SensorCapture a, b;
  ASSERT_EQ(ReadDepth(mm, k, &a), "");
  ASSERT_EQ(ReadDepth(m, k, &b), "");
  EXPECT_EQ(a.depth_mm, (std::vector<std::uint16_t>{1000, 0, 2000, 1500}));
  EXPECT_EQ(b.depth_m, (std::vector<float>{1.0f, 0.0f, 2.0f, 1.5f}));
  EXPECT_TRUE(a.xyz.empty());
  EXPECT_TRUE(b.xyz.empty());
  EXPECT_EQ(a.width, 2u);
  EXPECT_EQ(a.height, 2u);
  SensorCapture c;
  EXPECT_NE(ReadDepth(mm, CameraModel{4, 2, 100, 100, 0, 0}, &c).find("CameraInfo"),
            std::string::npos);
  sensor_msgs::Image colour = mm;
  colour.encoding = sensor_msgs::image_encodings::RGB8;
  EXPECT_NE(ReadDepth(colour, k, &c), "");
  // Fewer bytes than step x height, or a step shorter than a row: refused before any read.
  sensor_msgs::Image short_data = mm;
  short_data.data.resize(5);
  EXPECT_NE(ReadDepth(short_data, k, &c).find("bytes"), std::string::npos);
  sensor_msgs::Image no_columns = mm;
  no_columns.width = 0;
  EXPECT_NE(ReadDepth(no_columns, CameraModel{0, 2, 100, 100, 0, 0}, &c).find("empty"),
            std::string::npos);
  sensor_msgs::Image short_step = mm;
  short_step.step = 2;
  EXPECT_NE(ReadDepth(short_step, k, &c).find("bytes"), std::string::npos);
}

TEST(RosConvertTest, AnRgbImageArrivesAsBgr) {
  sensor_msgs::Image rgb;
  rgb.width = 2;
  rgb.height = 1;
  rgb.encoding = sensor_msgs::image_encodings::RGB8;
  rgb.step = 6;
  rgb.data = {1, 2, 3, 4, 5, 6};
  SensorCapture c;
  ASSERT_EQ(ReadColour(rgb, &c), "");
  EXPECT_EQ(c.bgr, (std::vector<std::uint8_t>{3, 2, 1, 6, 5, 4}));
  sensor_msgs::Image bad = rgb;
  bad.encoding = "no_such_encoding";
  EXPECT_NE(ReadColour(bad, &c), "");
  // No pixels: an empty image (ferretd says what it thinks of it), nothing read or allocated.
  sensor_msgs::Image tall_and_empty = rgb;
  tall_and_empty.width = 0;
  tall_and_empty.height = 0x7FFFFFFFu;
  tall_and_empty.step = 0;
  ASSERT_EQ(ReadColour(tall_and_empty, &c), "");
  EXPECT_TRUE(c.bgr.empty());
  sensor_msgs::Image huge = rgb;
  huge.width = huge.height = 1u << 16;
  EXPECT_NE(ReadColour(huge, &c).find("more than"), std::string::npos);
  // A 16-bit image whose step is not a whole number of pixels: OpenCV's own exception, caught.
  sensor_msgs::Image odd_step;
  odd_step.width = 1;
  odd_step.height = 1;
  odd_step.encoding = sensor_msgs::image_encodings::MONO16;
  odd_step.step = 3;
  odd_step.data.assign(3, 0);
  EXPECT_NE(ReadColour(odd_step, &c), "");
  sensor_msgs::Image truncated = rgb;
  truncated.height = 1000;  // 1000 rows claimed, one sent
  EXPECT_NE(ReadColour(truncated, &c).find("bytes"), std::string::npos);
}

TEST(RosConvertTest, CameraInfoJointsAndTransformsReadBack) {
  const SensorCapture c = SmallCapture();
  const CameraModel k = ReadCameraInfo(ToCameraInfoMessage(c, "cam", ros::Time(5)));
  EXPECT_EQ(k.width, 3u);
  EXPECT_EQ(k.fx, 525);
  EXPECT_EQ(k.cy, 0.5);

  SensorCapture joints;
  joints.head_pan = 0.25;
  joints.head_tilt = 0.5;
  joints.lift_height = 0.3;
  Joints read;
  EXPECT_TRUE(ReadJoints(ToJointStateMessage(joints, "pan", "tilt", "lift", ros::Time(5)), "pan",
                         "tilt", "lift", &read));
  EXPECT_EQ(read.head_tilt, 0.5);
  EXPECT_EQ(read.lift_height, 0.3);
  Joints partial;
  partial.lift_height = 9;
  EXPECT_FALSE(ReadJoints(ToJointStateMessage(joints, "pan", "tilt", "other", ros::Time(5)), "pan",
                          "tilt", "lift", &partial));
  EXPECT_EQ(partial.head_pan, 0.25);
  EXPECT_EQ(partial.lift_height, 9);  // not in the message: left alone

  for (double yaw : {0.0, 1.0, -2.5, 3.1}) {
    const Pose2 p = ToPose2(
        ToTransformMessage(PlanarPose3({1.5, -0.5, yaw}), "map", "base", ros::Time(5)).transform);
    EXPECT_EQ(p.x, 1.5);
    EXPECT_NEAR(p.yaw, yaw, 1e-15);
  }
}

TEST(RosConvertTest, APlannedActionReadsBackAsThePlannedStep) {
  PlannedStep s;
  s.session_id = "s-1";
  s.sequence = 4;
  s.action_id = 12;
  s.kind = ActionKind::kRemoveObject;
  s.name = "remove object 3";
  s.object_id = 3;
  s.box.pose = {0.5, 0.25, 0.8, std::cos(0.3), 0, 0, std::sin(0.3)};
  s.box.yaw = 0.6;
  s.box.sx = 0.1;
  s.box.sz = 0.2;
  s.grasp_pose = {0.4, 0.2, 0.9, 0, 1, 0, 0};
  s.place_pose.y = -1;
  const ferret_msgs::PlannedAction m = ToMessage(s, "map", ros::Time(5));
  EXPECT_EQ(m.kind, ferret_msgs::PlannedAction::REMOVE_OBJECT);
  EXPECT_EQ(m.header.frame_id, "map");
  const PlannedStep r = FromMessage(m);
  EXPECT_EQ(r.kind, s.kind);
  EXPECT_EQ(r.action_id, 12u);
  EXPECT_EQ(r.object_id, 3u);
  EXPECT_NEAR(r.box.yaw, 0.6, 1e-12);
  EXPECT_EQ(r.box.sz, 0.2);
  EXPECT_EQ(r.grasp_pose.qx, 1);
  EXPECT_EQ(r.place_pose.y, -1);
  ferret_msgs::PlannedAction unknown = m;
  unknown.kind = 42;
  EXPECT_EQ(FromMessage(unknown).kind, ActionKind::kNone);
}

TEST(BeliefMarkersTest, ObjectsGuessAndPosesAreDrawnAfterClearingTheLastOnes) {
  BeliefView v;
  v.objects.push_back({1, {}, 0.9, false});
  v.objects.push_back({2, {}, 0.1, true});
  v.objects[0].box.sx = 0.1;
  v.guess.push_back({0, 0, 0.7, 0.02});
  v.guess.push_back({0.1, 0, 0.7, 0.01});
  v.cell_size = 0.05;
  v.base_poses.push_back({"front", {1, 0, 3.14}});
  v.declared_object_id = 1;
  const visualization_msgs::MarkerArray a = BeliefMarkers(v, "map", ros::Time(5));
  ASSERT_FALSE(a.markers.empty());
  EXPECT_EQ(a.markers[0].action, visualization_msgs::Marker::DELETEALL);
  int objects = 0, declared = 0, guess_points = 0, arrows = 0;
  for (const auto& m : a.markers) {
    if (m.ns == "objects") ++objects;
    if (m.ns == "declared") ++declared;
    if (m.ns == "guess") guess_points += static_cast<int>(m.points.size());
    if (m.ns == "base_poses") ++arrows;
    if (m.ns == "objects" && m.id == 0) {
      EXPECT_GT(m.color.r, m.color.b);  // likely: red
    }
  }
  EXPECT_EQ(objects, 2);
  EXPECT_EQ(declared, 1);
  EXPECT_EQ(guess_points, 2);
  EXPECT_EQ(arrows, 1);
}

TEST(BridgeNodeOptionsTest, AParameterOutOfRangeIsNamed) {
  EXPECT_TRUE(BridgeNodeOptions().Validate().ok());
  BridgeNodeOptions o;
  o.frame_buffer = 0;
  EXPECT_NE(o.Validate().message().find("~frame_buffer"), std::string::npos);
  o = {};
  o.action_timeout_seconds = 0;
  EXPECT_NE(o.Validate().message().find("~action_timeout_seconds"), std::string::npos);
  o = {};
  o.sync_slop_seconds = NAN;
  EXPECT_NE(o.Validate().message().find("~sync_slop_seconds"), std::string::npos);
  o = {};
  o.tf_timeout_seconds = 0;  // no waiting for tf is allowed
  EXPECT_TRUE(o.Validate().ok());
}

}  // namespace
}  // namespace ferret::client::ros_bridge
