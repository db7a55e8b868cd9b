#include "server/convert/point_cloud_convert.h"

#include <cstring>

#include <fmt/format.h>

namespace ferret::server {

std::size_t BytesPerPoint(ferret::v1::PointCloud::Encoding encoding) {
  switch (encoding) {
    case ferret::v1::PointCloud::ENCODING_XYZ_F32:
      return 12;
    case ferret::v1::PointCloud::ENCODING_XYZRGB_F32:
      return 16;
    default:
      return 0;
  }
}

absl::StatusOr<perception::PointCloud> FromProto(const ferret::v1::PointCloud& wire,
                                                 const perception::CloudLimits& limits) {
  const std::size_t stride = BytesPerPoint(wire.encoding());
  if (stride == 0) {
    return absl::InvalidArgumentError(
        fmt::format("PointCloud.encoding = {}, must be ENCODING_XYZ_F32 or ENCODING_XYZRGB_F32",
                    static_cast<int>(wire.encoding())));
  }
  const std::string& data = wire.data();
  if (data.empty()) return absl::InvalidArgumentError("PointCloud.data is empty");
  if (data.size() % stride != 0) {
    return absl::InvalidArgumentError(fmt::format(
        "PointCloud.data has {} bytes, not a multiple of {} bytes per point", data.size(), stride));
  }
  const std::size_t n = data.size() / stride;
  if (n > limits.max_points) {
    return absl::ResourceExhaustedError(
        fmt::format("point cloud has {} points, more than the limit of {}", n, limits.max_points));
  }
  perception::PointCloud cloud;
  cloud.width = wire.width();
  cloud.height = wire.height();
  cloud.points.resize(n);
  const bool has_rgb = stride == 16;
  if (has_rgb) cloud.rgb.resize(n);
  const char* p = data.data();
  for (std::size_t i = 0; i < n; ++i, p += stride) {
    float xyz[3];
    std::memcpy(xyz, p, sizeof xyz);
    cloud.points[i] = Eigen::Vector3f(xyz[0], xyz[1], xyz[2]);
    if (has_rgb) {
      std::uint32_t rgb;
      std::memcpy(&rgb, p + 12, sizeof rgb);
      cloud.rgb[i] = rgb & 0x00FFFFFFu;
    }
  }
  if (absl::Status s = cloud.Validate(limits); !s.ok()) return s;
  return cloud;
}

}  // namespace ferret::server
