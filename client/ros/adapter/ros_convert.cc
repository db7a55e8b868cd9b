#include "client/ros/adapter/ros_convert.h"

#include <cmath>
#include <cstring>
#include <limits>

#include <cv_bridge/cv_bridge.h>
#include <sensor_msgs/image_encodings.h>

#include "client/ros/core/depth_points.h"

namespace ferret::client::ros_bridge {
namespace {

const sensor_msgs::PointField* Field(const sensor_msgs::PointCloud2& cloud, const char* name) {
  for (const sensor_msgs::PointField& f : cloud.fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

float ReadFloat(const std::uint8_t* p, bool big_endian) {
  std::uint8_t b[4];
  std::memcpy(b, p, 4);
  if (big_endian) {
    std::swap(b[0], b[3]);
    std::swap(b[1], b[2]);
  }
  float v;
  std::memcpy(&v, b, 4);
  return v;
}

// cv_bridge reads an image's rows wherever its header says they are: check that they are there.
std::string CheckImageBytes(const sensor_msgs::Image& m, const char* what) {
  std::uint64_t pixel_bytes = 0;
  try {
    pixel_bytes =
        static_cast<std::uint64_t>(sensor_msgs::image_encodings::numChannels(m.encoding)) *
        static_cast<std::uint64_t>(sensor_msgs::image_encodings::bitDepth(m.encoding)) / 8;
  } catch (const std::runtime_error&) {
    return std::string(what) + ": unknown encoding '" + m.encoding + "'";
  }
  if (std::uint64_t{m.width} * m.height > kMaxImagePixels) {
    return std::string(what) + ": " + std::to_string(m.width) + "x" + std::to_string(m.height) +
           " pixels, more than " + std::to_string(kMaxImagePixels);
  }
  if (m.step < std::uint64_t{m.width} * pixel_bytes ||
      std::uint64_t{m.step} * m.height > m.data.size()) {
    return std::string(what) + ": " + std::to_string(m.data.size()) + " bytes for " +
           std::to_string(m.height) + " rows of step " + std::to_string(m.step) + " (" +
           std::to_string(m.width) + " pixels of " + std::to_string(pixel_bytes) + " bytes)";
  }
  return "";
}

// An image message's header and geometry (little-endian, rows unpadded), without its bytes.
sensor_msgs::Image ImageMessage(const std::string& frame, const ros::Time& stamp,
                                std::uint32_t width, std::uint32_t height,
                                const std::string& encoding, std::uint32_t bytes_per_pixel) {
  sensor_msgs::Image m;
  m.header.frame_id = frame;
  m.header.stamp = stamp;
  m.width = width;
  m.height = height;
  m.encoding = encoding;
  m.is_bigendian = 0;
  m.step = bytes_per_pixel * width;
  return m;
}

}  // namespace

std::string ReadCloud(const sensor_msgs::PointCloud2& cloud, SensorCapture* capture) {
  const sensor_msgs::PointField* f[3] = {Field(cloud, "x"), Field(cloud, "y"), Field(cloud, "z")};
  for (const sensor_msgs::PointField* field : f) {
    if (field == nullptr || field->datatype != sensor_msgs::PointField::FLOAT32) {
      return "the cloud has no FLOAT32 x, y and z fields";
    }
    if (std::uint64_t{field->offset} + 4 > cloud.point_step) {
      return "a field lies outside point_step";
    }
  }
  const std::size_t w = cloud.width, h = cloud.height;
  // Bounded first, so that the size arithmetic below cannot overflow (and a bogus header
  // cannot make the node allocate without bound).
  if (w * h > kMaxCloudPoints) {
    return "the cloud has " + std::to_string(w * h) + " points, more than " +
           std::to_string(kMaxCloudPoints);
  }
  if (w == 0 || h == 0) {  // no points: ferretd refuses the empty cloud with its reason
    capture->xyz.clear();
    capture->depth_mm.clear();
    capture->depth_m.clear();
    capture->width = capture->height = 0;
    return "";
  }
  if (cloud.row_step < w * cloud.point_step ||
      cloud.data.size() < (h - 1) * std::size_t{cloud.row_step} + w * cloud.point_step) {
    return "the cloud's data is shorter than width, height and its steps say";
  }
  capture->depth_mm.clear();
  capture->depth_m.clear();
  capture->xyz.assign(w * h * 3, std::numeric_limits<float>::quiet_NaN());
  for (std::size_t r = 0; r < h; ++r) {
    const std::uint8_t* row = cloud.data.data() + r * cloud.row_step;
    for (std::size_t c = 0; c < w; ++c) {
      const std::uint8_t* point = row + c * cloud.point_step;
      float* out = &capture->xyz[(r * w + c) * 3];
      for (int k = 0; k < 3; ++k) {
        const float v = ReadFloat(point + f[k]->offset, cloud.is_bigendian);
        if (std::isfinite(v)) out[k] = v;
      }
    }
  }
  const bool organized = h > 1;
  capture->width = organized ? static_cast<std::uint32_t>(w) : 0;
  capture->height = organized ? static_cast<std::uint32_t>(h) : 0;
  return "";
}

std::string ReadDepth(const sensor_msgs::Image& depth, const CameraModel& camera,
                      SensorCapture* capture) {
  if (depth.width != camera.width || depth.height != camera.height) {
    return "the depth image is " + std::to_string(depth.width) + "x" +
           std::to_string(depth.height) + ", its CameraInfo " + std::to_string(camera.width) + "x" +
           std::to_string(camera.height);
  }
  if (depth.width == 0 || depth.height == 0) return "the depth image is empty";
  if (std::string error = CheckImageBytes(depth, "depth image"); !error.empty()) return error;
  cv_bridge::CvImageConstPtr image;
  try {
    image = cv_bridge::toCvShare(depth, nullptr);
  } catch (const std::exception& e) {  // cv_bridge's own, or OpenCV's (a step it cannot use)
    return std::string("depth image: ") + e.what();
  }
  if (!(camera.fx > 0) || !(camera.fy > 0)) {
    return "the CameraInfo's focal lengths are not positive";
  }
  // Forwarded as the driver published it: the server back-projects it (SensorFrame.depth).
  const cv::Mat& m = image->image;
  const std::size_t w = depth.width;
  if (m.type() == CV_16UC1) {
    capture->depth_m.clear();
    capture->depth_mm.resize(w * depth.height);
    for (int r = 0; r < m.rows; ++r) {
      std::memcpy(&capture->depth_mm[static_cast<std::size_t>(r) * w], m.ptr<std::uint16_t>(r),
                  w * sizeof(std::uint16_t));
    }
  } else if (m.type() == CV_32FC1) {
    capture->depth_mm.clear();
    capture->depth_m.resize(w * depth.height);
    for (int r = 0; r < m.rows; ++r) {
      std::memcpy(&capture->depth_m[static_cast<std::size_t>(r) * w], m.ptr<float>(r),
                  w * sizeof(float));
    }
  } else {
    return "depth encoding '" + depth.encoding + "': want 16UC1 (mm) or 32FC1 (m)";
  }
  capture->xyz.clear();
  capture->width = depth.width;
  capture->height = depth.height;
  return "";
}

std::string ReadColour(const sensor_msgs::Image& image, SensorCapture* capture) {
  if (image.width == 0 || image.height == 0) {  // no pixels: ferretd refuses it with its reason
    capture->bgr.clear();
    return "";
  }
  if (std::string error = CheckImageBytes(image, "colour image"); !error.empty()) return error;
  cv_bridge::CvImagePtr bgr;
  try {
    bgr = cv_bridge::toCvCopy(image, sensor_msgs::image_encodings::BGR8);
  } catch (const std::exception& e) {  // cv_bridge's own, or OpenCV's (a step it cannot use)
    return std::string("colour image: ") + e.what();
  }
  const cv::Mat& m = bgr->image;
  capture->bgr.resize(m.total() * 3);
  for (int r = 0; r < m.rows; ++r) {
    std::memcpy(&capture->bgr[static_cast<std::size_t>(r) * static_cast<std::size_t>(m.cols) * 3],
                m.ptr(r), static_cast<std::size_t>(m.cols) * 3);
  }
  return "";
}

CameraModel ReadCameraInfo(const sensor_msgs::CameraInfo& info) {
  return {info.width, info.height, info.K[0], info.K[4], info.K[2], info.K[5]};
}

bool ReadJoints(const sensor_msgs::JointState& state, const std::string& head_pan_joint,
                const std::string& head_tilt_joint, const std::string& lift_joint, Joints* joints) {
  bool all = true;
  auto read = [&](const std::string& name, double* out) {
    if (name.empty()) return;
    for (std::size_t i = 0; i < state.name.size() && i < state.position.size(); ++i) {
      if (state.name[i] == name) {
        *out = state.position[i];
        return;
      }
    }
    all = false;
  };
  read(head_pan_joint, &joints->head_pan);
  read(head_tilt_joint, &joints->head_tilt);
  read(lift_joint, &joints->lift_height);
  return all;
}

Pose3 ToPose3(const geometry_msgs::Transform& t) {
  return {t.translation.x, t.translation.y, t.translation.z, t.rotation.w,
          t.rotation.x,    t.rotation.y,    t.rotation.z};
}

Pose2 ToPose2(const geometry_msgs::Transform& t) {
  const geometry_msgs::Quaternion& q = t.rotation;
  return {t.translation.x, t.translation.y,
          std::atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))};
}

geometry_msgs::Pose ToPoseMessage(const Pose3& p) {
  geometry_msgs::Pose m;
  m.position.x = p.x;
  m.position.y = p.y;
  m.position.z = p.z;
  m.orientation.w = p.qw;
  m.orientation.x = p.qx;
  m.orientation.y = p.qy;
  m.orientation.z = p.qz;
  return m;
}

Pose3 ToPose3(const geometry_msgs::Pose& m) {
  return {m.position.x,    m.position.y,    m.position.z,   m.orientation.w,
          m.orientation.x, m.orientation.y, m.orientation.z};
}

ferret_msgs::ObjectBox ToMessage(const Box& b) {
  ferret_msgs::ObjectBox m;
  m.pose = ToPoseMessage(b.pose);
  m.size.x = b.sx;
  m.size.y = b.sy;
  m.size.z = b.sz;
  return m;
}

ferret_msgs::PlannedAction ToMessage(const PlannedStep& s, const std::string& map_frame,
                                     const ros::Time& stamp) {
  ferret_msgs::PlannedAction m;
  m.header.frame_id = map_frame;
  m.header.stamp = stamp;
  m.session_id = s.session_id;
  m.sequence = s.sequence;
  m.action_id = s.action_id;
  m.kind = static_cast<std::uint8_t>(s.kind);
  m.name = s.name;
  m.done = s.done;
  m.overridden = s.overridden;
  m.index = s.index;
  m.config_name = s.config_name;
  m.base_pose.x = s.base_pose.x;
  m.base_pose.y = s.base_pose.y;
  m.base_pose.theta = s.base_pose.yaw;
  m.head_pan = s.head_pan;
  m.head_tilt = s.head_tilt;
  m.lift_height = s.lift_height;
  m.object_id = s.object_id;
  m.box = ToMessage(s.box);
  m.grasp_pose = ToPoseMessage(s.grasp_pose);
  m.place_pose = ToPoseMessage(s.place_pose);
  m.probability = s.probability;
  return m;
}

PlannedStep FromMessage(const ferret_msgs::PlannedAction& m) {
  PlannedStep s;
  s.session_id = m.session_id;
  s.sequence = m.sequence;
  s.action_id = m.action_id;
  s.kind = m.kind <= static_cast<std::uint8_t>(ActionKind::kDeclareTarget)
               ? static_cast<ActionKind>(m.kind)
               : ActionKind::kNone;
  s.name = m.name;
  s.done = m.done;
  s.overridden = m.overridden;
  s.index = m.index;
  s.config_name = m.config_name;
  s.base_pose = {m.base_pose.x, m.base_pose.y, m.base_pose.theta};
  s.head_pan = m.head_pan;
  s.head_tilt = m.head_tilt;
  s.lift_height = m.lift_height;
  s.object_id = m.object_id;
  s.box.pose = ToPose3(m.box.pose);
  s.box.yaw = 2 * std::atan2(m.box.pose.orientation.z, m.box.pose.orientation.w);
  s.box.sx = m.box.size.x;
  s.box.sy = m.box.size.y;
  s.box.sz = m.box.size.z;
  s.grasp_pose = ToPose3(m.grasp_pose);
  s.place_pose = ToPose3(m.place_pose);
  s.probability = m.probability;
  return s;
}

sensor_msgs::PointCloud2 ToCloudMessage(const SensorCapture& c, const std::string& frame,
                                        const ros::Time& stamp) {
  sensor_msgs::PointCloud2 m;
  m.header.frame_id = frame;
  m.header.stamp = stamp;
  const std::size_t points = c.xyz.size() / 3;
  const bool organized = c.width != 0 && std::size_t{c.width} * c.height == points;
  m.width = organized ? c.width : static_cast<std::uint32_t>(points);
  m.height = organized ? c.height : 1;
  const char* names[3] = {"x", "y", "z"};
  for (std::uint32_t k = 0; k < 3; ++k) {
    sensor_msgs::PointField f;
    f.name = names[k];
    f.offset = 4 * k;
    f.datatype = sensor_msgs::PointField::FLOAT32;
    f.count = 1;
    m.fields.push_back(f);
  }
  m.is_bigendian = false;
  m.point_step = 12;
  m.row_step = 12 * m.width;
  m.is_dense = false;
  m.data.resize(c.xyz.size() * sizeof(float));
  std::memcpy(m.data.data(), c.xyz.data(), m.data.size());
  return m;
}

sensor_msgs::Image ToDepthMessage(const SensorCapture& c, const std::string& frame,
                                  const ros::Time& stamp) {
  sensor_msgs::Image m =
      ImageMessage(frame, stamp, c.width, c.height, sensor_msgs::image_encodings::TYPE_16UC1, 2);
  const std::vector<std::uint16_t> mm = DepthMillimetresOf(c.xyz);
  m.data.resize(mm.size() * sizeof(std::uint16_t));
  std::memcpy(m.data.data(), mm.data(), m.data.size());
  return m;
}

sensor_msgs::Image ToImageMessage(const SensorCapture& c, const std::string& frame,
                                  const ros::Time& stamp) {
  sensor_msgs::Image m = ImageMessage(frame, stamp, c.camera.width, c.camera.height,
                                      sensor_msgs::image_encodings::BGR8, 3);
  m.data = c.bgr;
  return m;
}

sensor_msgs::CameraInfo ToCameraInfoMessage(const SensorCapture& c, const std::string& frame,
                                            const ros::Time& stamp) {
  sensor_msgs::CameraInfo m;
  m.header.frame_id = frame;
  m.header.stamp = stamp;
  m.width = c.camera.width;
  m.height = c.camera.height;
  m.distortion_model = "plumb_bob";
  m.D.assign(5, 0.0);
  m.K = {c.camera.fx, 0, c.camera.cx, 0, c.camera.fy, c.camera.cy, 0, 0, 1};
  m.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  m.P = {c.camera.fx, 0, c.camera.cx, 0, 0, c.camera.fy, c.camera.cy, 0, 0, 0, 1, 0};
  return m;
}

geometry_msgs::TransformStamped ToTransformMessage(const Pose3& p, const std::string& parent,
                                                   const std::string& child,
                                                   const ros::Time& stamp) {
  geometry_msgs::TransformStamped m;
  m.header.frame_id = parent;
  m.header.stamp = stamp;
  m.child_frame_id = child;
  m.transform.translation.x = p.x;
  m.transform.translation.y = p.y;
  m.transform.translation.z = p.z;
  m.transform.rotation.w = p.qw;
  m.transform.rotation.x = p.qx;
  m.transform.rotation.y = p.qy;
  m.transform.rotation.z = p.qz;
  return m;
}

Pose3 PlanarPose3(const Pose2& p) {
  return {p.x, p.y, 0, std::cos(p.yaw / 2), 0, 0, std::sin(p.yaw / 2)};
}

sensor_msgs::JointState ToJointStateMessage(const SensorCapture& c,
                                            const std::string& head_pan_joint,
                                            const std::string& head_tilt_joint,
                                            const std::string& lift_joint, const ros::Time& stamp) {
  sensor_msgs::JointState m;
  m.header.stamp = stamp;
  m.name = {head_pan_joint, head_tilt_joint, lift_joint};
  m.position = {c.head_pan, c.head_tilt, c.lift_height};
  return m;
}

}  // namespace ferret::client::ros_bridge
