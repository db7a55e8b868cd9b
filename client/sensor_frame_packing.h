// Packing a robot's point cloud and image into the wire SensorFrame, so that robot code never
// writes byte loops. Packed clouds are little-endian float32, exactly as
// ferret.v1.PointCloud documents (12 bytes per point for XYZ, 16 for XYZRGB).
#pragma once

#include <cstdint>
#include <span>
#include <string_view>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ferret/v1/observation.pb.h"
#include "world/camera.h"

namespace ferret::client {

// An unorganized cloud of points (camera frame, metres).
ferret::v1::PointCloud PackXyz(std::span<const Eigen::Vector3f> points);

// An organized cloud: points.size() must be width * height (row-major, NaN for invalid).
// Returns an empty cloud (no data) when the sizes disagree.
ferret::v1::PointCloud PackXyzOrganized(std::span<const Eigen::Vector3f> points,
                                        std::uint32_t width, std::uint32_t height);

// Points as a flat buffer of x, y, z floats (a PointCloud2's or a depth image's unpacked
// points): organized when width * height == xyz.size() / 3, unorganized when both are 0.
// Returns an empty cloud when xyz.size() is not a multiple of 3 or the sizes disagree.
ferret::v1::PointCloud PackXyzFloats(std::span<const float> xyz, std::uint32_t width,
                                     std::uint32_t height);

// Points with colours (0x00RRGGBB per point); sizes must match, else an empty cloud.
ferret::v1::PointCloud PackXyzRgb(std::span<const Eigen::Vector3f> points,
                                  std::span<const std::uint32_t> rgb, std::uint32_t width = 0,
                                  std::uint32_t height = 0);

// A depth (metres) as a 16-bit depth image holds it: millimetres, rounded; 0 for no reading
// (not finite, not positive, or beyond 65.535 m).
std::uint16_t DepthMillimetres(float z);

// An organized cloud's depth (z) as a raw 16-bit depth image in millimetres, a sixth of the
// cloud's bytes (0 where a point is invalid or beyond 65.535 m; depth quantized to 1 mm).
// Empty (no data) when the sizes disagree.
ferret::v1::DepthImage PackDepthMono16(std::span<const Eigen::Vector3f> points, std::uint32_t width,
                                       std::uint32_t height);

// How a frame carries its geometry: the organized cloud, or the depth image the server
// back-projects through the intrinsics (what a depth camera's driver publishes).
enum class FrameGeometry { kCloud, kDepth16 };
// The programs' --frames names: "cloud" and "depth" (anything else is kCloud).
FrameGeometry FrameGeometryFromName(std::string_view name);

// A whole frame: the organized cloud (`width` x `height`) or its depth image, its BGR image of
// the same size (`bgr`: 3 bytes per pixel), the intrinsics and the camera's optical frame in
// the robot's base frame. The geometry is empty when the sizes disagree (the server then
// refuses the frame).
ferret::v1::SensorFrame PackSensorFrame(std::span<const Eigen::Vector3f> points,
                                        std::uint32_t width, std::uint32_t height,
                                        std::span<const std::uint8_t> bgr,
                                        const world::Intrinsics& intrinsics,
                                        const Eigen::Isometry3d& camera_in_base,
                                        FrameGeometry geometry = FrameGeometry::kCloud);

}  // namespace ferret::client
