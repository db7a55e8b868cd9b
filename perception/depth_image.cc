#include "perception/depth_image.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <fmt/format.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "perception/image.h"

namespace ferret::perception {
namespace {

static_assert(std::endian::native == std::endian::little,
              "raw depth images are little-endian; add byte swapping for this platform");

const char* Name(DepthEncoding e) {
  switch (e) {
    case DepthEncoding::kMono16Millimetres:
      return "16-bit millimetre";
    case DepthEncoding::kPng16Millimetres:
      return "16-bit PNG";
    case DepthEncoding::kFloat32Metres:
      return "float32 metre";
  }
  return "unknown";
}

// The organized cloud of the pixels' depths: depth_of(i) is pixel i's z in metres (row-major);
// a pixel without a reading becomes a NaN point.
template <typename Depth>
void BackProject(int width, int height, const world::Intrinsics& in, Depth depth_of,
                 PointCloud* cloud) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cloud->width = static_cast<std::uint32_t>(width);
  cloud->height = static_cast<std::uint32_t>(height);
  cloud->points.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  for (int v = 0; v < height; ++v) {
    const double row = (v - in.cy) / in.fy;
    for (int u = 0; u < width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * width + u;
      const double z = depth_of(i);
      if (!(z > 0.0) || !std::isfinite(z)) {
        cloud->points[i] = {nan, nan, nan};
        continue;
      }
      cloud->points[i] = {static_cast<float>((u - in.cx) / in.fx * z), static_cast<float>(row * z),
                          static_cast<float>(z)};
    }
  }
}

}  // namespace

absl::StatusOr<PointCloud> CloudFromDepth(std::string_view data, DepthEncoding encoding, int width,
                                          int height, const world::Intrinsics& intrinsics,
                                          const CloudLimits& limits) {
  if (data.empty()) return absl::InvalidArgumentError("depth image data is empty");
  if (!(intrinsics.fx > 0.0) || !(intrinsics.fy > 0.0) || !std::isfinite(intrinsics.fx) ||
      !std::isfinite(intrinsics.fy) || !std::isfinite(intrinsics.cx) ||
      !std::isfinite(intrinsics.cy)) {
    return absl::InvalidArgumentError(
        "depth image: the intrinsics' fx, fy must be finite and > 0, cx, cy finite");
  }
  if (encoding == DepthEncoding::kPng16Millimetres) {
    const auto declared = DeclaredSize(data);
    if (!declared || data.size() < 26 || data[0] != '\x89') {
      return absl::InvalidArgumentError(
          fmt::format("depth image data ({} bytes) is not a PNG file (no PNG signature and IHDR)",
                      data.size()));
    }
    // IHDR after the size: bit depth, colour type (0: greyscale).
    const auto bit_depth = static_cast<unsigned char>(data[24]);
    const auto colour_type = static_cast<unsigned char>(data[25]);
    if (bit_depth != 16 || colour_type != 0) {
      return absl::InvalidArgumentError(fmt::format(
          "depth image PNG has bit depth {} and colour type {}, must be 16-bit greyscale",
          bit_depth, colour_type));
    }
    if ((width != 0 && static_cast<std::uint32_t>(width) != declared->first) ||
        (height != 0 && static_cast<std::uint32_t>(height) != declared->second)) {
      return absl::InvalidArgumentError(fmt::format("depth image says {}x{} but the PNG is {}x{}",
                                                    width, height, declared->first,
                                                    declared->second));
    }
    width = static_cast<int>(std::min<std::uint32_t>(declared->first, 1u << 30));
    height = static_cast<int>(std::min<std::uint32_t>(declared->second, 1u << 30));
  }
  if (width <= 0 || height <= 0) {
    return absl::InvalidArgumentError(
        fmt::format("depth image is {}x{}, must be at least 1x1", width, height));
  }
  const std::uint64_t pixels =
      static_cast<std::uint64_t>(width) * static_cast<std::uint64_t>(height);
  if (pixels > limits.max_points) {
    return absl::ResourceExhaustedError(
        fmt::format("depth image has {} pixels, at most {} (CloudLimits::max_points)", pixels,
                    limits.max_points));
  }
  if (width != intrinsics.width || height != intrinsics.height) {
    return absl::InvalidArgumentError(
        fmt::format("depth image is {}x{} but the intrinsics are {}x{}", width, height,
                    intrinsics.width, intrinsics.height));
  }
  PointCloud cloud;
  try {
    if (encoding == DepthEncoding::kPng16Millimetres) {
      const cv::Mat buffer(1, static_cast<int>(data.size()), CV_8UC1,
                           const_cast<char*>(data.data()));
      const cv::Mat decoded = cv::imdecode(buffer, cv::IMREAD_UNCHANGED);
      if (decoded.empty() || decoded.type() != CV_16UC1 || decoded.cols != width ||
          decoded.rows != height || !decoded.isContinuous()) {
        return absl::InvalidArgumentError(
            fmt::format("depth image data ({} bytes) is not a decodable 16-bit PNG of {}x{}",
                        data.size(), width, height));
      }
      const auto* mm = decoded.ptr<std::uint16_t>();
      BackProject(
          width, height, intrinsics, [mm](std::size_t i) { return mm[i] * 1e-3; }, &cloud);
    } else {
      const std::size_t bytes = encoding == DepthEncoding::kMono16Millimetres ? 2 : 4;
      if (data.size() != pixels * bytes) {
        return absl::InvalidArgumentError(
            fmt::format("raw {} depth image of {}x{} needs {} bytes, got {}", Name(encoding), width,
                        height, pixels * bytes, data.size()));
      }
      const char* raw = data.data();
      if (encoding == DepthEncoding::kMono16Millimetres) {
        BackProject(
            width, height, intrinsics,
            [raw](std::size_t i) {
              std::uint16_t mm = 0;
              std::memcpy(&mm, raw + 2 * i, 2);
              return mm * 1e-3;
            },
            &cloud);
      } else {
        BackProject(
            width, height, intrinsics,
            [raw](std::size_t i) {
              float m = 0.0f;
              std::memcpy(&m, raw + 4 * i, 4);
              return static_cast<double>(m);
            },
            &cloud);
      }
    }
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(
        fmt::format("depth image could not be decoded: {}", e.what()));
  }
  if (absl::Status s = cloud.Validate(limits); !s.ok()) {
    return absl::Status(s.code(), fmt::format("depth image: {}", std::string(s.message())));
  }
  return cloud;
}

std::string EncodeDepthPng16(const PointCloud& cloud) {
  if (!cloud.organized()) return {};
  std::vector<std::uint16_t> mm(cloud.points.size(), 0);
  for (std::size_t i = 0; i < mm.size(); ++i) {
    const float z = cloud.points[i].z();
    if (std::isfinite(z) && z > 0.0f && z * 1000.0f < 65535.5f) {
      mm[i] = static_cast<std::uint16_t>(std::lround(z * 1000.0f));
    }
  }
  try {
    const cv::Mat image(static_cast<int>(cloud.height), static_cast<int>(cloud.width), CV_16UC1,
                        mm.data());
    std::vector<unsigned char> png;
    // Fast compression: a robot encodes every frame.
    if (!cv::imencode(".png", image, png, {cv::IMWRITE_PNG_COMPRESSION, 1})) return {};
    return {png.begin(), png.end()};
  } catch (const cv::Exception&) {
    return {};
  }
}

}  // namespace ferret::perception
