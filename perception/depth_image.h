// Depth images, as depth cameras' drivers publish them (ROS's 16UC1 in millimetres, 32FC1 in
// metres, either raw or as a 16-bit PNG), to the organized cloud perception's stages take.
//
// Pixel (u, v) with depth z metres becomes the point ((u - cx) z / fx, (v - cy) z / fy, z) of
// the camera's optical frame, exactly the pinhole model the intrinsics state; a pixel without a
// reading (0, NaN, negative or infinite) becomes a NaN point, which carving treats as
// unobserved. A 16-bit image in millimetres quantizes depth to 1 mm.
#pragma once

#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "perception/point_cloud.h"
#include "world/camera.h"

namespace ferret::perception {

enum class DepthEncoding {
  kMono16Millimetres,  // raw little-endian uint16, width * height * 2 bytes
  kPng16Millimetres,   // a 16-bit single-channel PNG file
  kFloat32Metres,      // raw little-endian float32, width * height * 4 bytes
};

// Decodes `data` and back-projects it through `intrinsics`. `width` x `height` is the image's
// size (for a PNG, 0 takes the file's; non-zero must match it) and must be the intrinsics'
// size. INVALID_ARGUMENT naming the problem (undecodable data, sizes that disagree, a PNG that
// is not 16-bit single-channel, intrinsics that are not finite and positive);
// RESOURCE_EXHAUSTED beyond limits.max_points pixels, checked before anything is decoded; the
// result is checked as any cloud (CloudLimits::min_valid_points). OpenCV errors never escape
// as exceptions.
absl::StatusOr<PointCloud> CloudFromDepth(std::string_view data, DepthEncoding encoding, int width,
                                          int height, const world::Intrinsics& intrinsics,
                                          const CloudLimits& limits = {});

// The inverse, for tools and tests: an organized cloud's z as a 16-bit PNG in millimetres
// (0 where a point is invalid or beyond 65.535 m). Empty on failure or for an unorganized cloud.
std::string EncodeDepthPng16(const PointCloud& cloud);

}  // namespace ferret::perception
