// What the ROS bridge reads from other nodes: a PointCloud2, a depth or colour Image with its
// CameraInfo, a JointState, an executive's PlannedAction, with every field (sizes, steps,
// offsets, encodings, names, bytes) drawn from the input, and converted. The messages are
// built field by field rather than deserialised: roscpp's own deserialiser sizes arrays from
// their length prefix before it checks the stream, and is not what this target tests.
// Compiled as C++17 with the ROS adapter (client/ros).
#include <fuzzer/FuzzedDataProvider.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "client/ros/adapter/ros_convert.h"

namespace {

namespace rb = ferret::client::ros_bridge;

std::string Name(FuzzedDataProvider& in) {
  static const char* kNames[] = {"x", "y", "z", "rgb", "intensity", ""};
  return in.ConsumeBool() ? in.PickValueInArray(kNames) : in.ConsumeRandomLengthString(8);
}

std::string Encoding(FuzzedDataProvider& in) {
  static const char* kEncodings[] = {"16UC1", "32FC1",  "rgb8", "bgr8",  "mono8",
                                     "bgra8", "mono16", "8UC3", "64FC1", "bayer_rggb8"};
  return in.ConsumeBool() ? in.PickValueInArray(kEncodings) : in.ConsumeRandomLengthString(12);
}

// A size that is usually small and sometimes anything.
std::uint32_t Size(FuzzedDataProvider& in) {
  return in.ConsumeBool() ? in.ConsumeIntegralInRange<std::uint32_t>(0, 64)
                          : in.ConsumeIntegral<std::uint32_t>();
}

std::vector<std::uint8_t> Bytes(FuzzedDataProvider& in) {
  return in.ConsumeBytes<std::uint8_t>(in.ConsumeIntegralInRange<std::size_t>(0, 1 << 16));
}

sensor_msgs::Image Image(FuzzedDataProvider& in) {
  sensor_msgs::Image m;
  m.width = Size(in);
  m.height = Size(in);
  m.step = Size(in);
  m.encoding = Encoding(in);
  m.is_bigendian = in.ConsumeBool();
  m.data = Bytes(in);
  return m;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  rb::SensorCapture capture;
  switch (in.ConsumeIntegralInRange<int>(0, 4)) {
    case 0: {
      sensor_msgs::PointCloud2 cloud;
      cloud.width = Size(in);
      cloud.height = Size(in);
      cloud.point_step = Size(in);
      cloud.row_step = Size(in);
      cloud.is_bigendian = in.ConsumeBool();
      const int fields = in.ConsumeIntegralInRange<int>(0, 5);
      for (int i = 0; i < fields; ++i) {
        sensor_msgs::PointField f;
        f.name = Name(in);
        f.offset = Size(in);
        f.datatype = in.ConsumeIntegralInRange<std::uint8_t>(0, 9);
        f.count = in.ConsumeIntegralInRange<std::uint32_t>(0, 2);
        cloud.fields.push_back(f);
      }
      cloud.data = Bytes(in);
      (void)rb::ReadCloud(cloud, &capture);
      break;
    }
    case 1: {
      sensor_msgs::CameraInfo info;
      info.width = Size(in);
      info.height = Size(in);
      for (double& k : info.K) k = in.ConsumeFloatingPoint<double>();
      const sensor_msgs::Image depth = Image(in);
      (void)rb::ReadDepth(depth, rb::ReadCameraInfo(info), &capture);
      break;
    }
    case 2:
      (void)rb::ReadColour(Image(in), &capture);
      break;
    case 3: {
      sensor_msgs::JointState joints;
      const int n = in.ConsumeIntegralInRange<int>(0, 4);
      for (int i = 0; i < n; ++i) joints.name.push_back(Name(in));
      const int p = in.ConsumeIntegralInRange<int>(0, 4);
      for (int i = 0; i < p; ++i) joints.position.push_back(in.ConsumeFloatingPoint<double>());
      rb::Joints read;
      (void)rb::ReadJoints(joints, "x", "y", "z", &read);
      break;
    }
    default: {
      ferret_msgs::PlannedAction action;
      action.kind = in.ConsumeIntegral<std::uint8_t>();
      action.action_id = in.ConsumeIntegral<std::uint64_t>();
      action.box.pose.orientation.w = in.ConsumeFloatingPoint<double>();
      action.box.pose.orientation.z = in.ConsumeFloatingPoint<double>();
      action.base_pose.theta = in.ConsumeFloatingPoint<double>();
      action.name = in.ConsumeRandomLengthString(64);
      (void)rb::ToMessage(rb::FromMessage(action), "map", {});
      break;
    }
  }
  return 0;
}
