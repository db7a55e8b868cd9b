// Reading PCD files (PCL's format, any of its encodings) into the perception module's cloud,
// and writing one.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "perception/image.h"
#include "perception/point_cloud.h"

namespace ferret::perception {

// Points and colours (when the file has rgb or rgba), organized when the file is.
// NOT_FOUND / INVALID_ARGUMENT when the file is missing or unreadable.
absl::StatusOr<PointCloud> LoadPcd(const std::string& path);

// Writes `cloud` as a binary PCD file (x y z, and rgb when the cloud has colours; organized
// when it is). INVALID_ARGUMENT when it cannot be written.
absl::Status SavePcd(const std::string& path, const PointCloud& cloud);

// The colours of an organized cloud as an image on its grid (black where there is none).
Image ColourImage(const PointCloud& cloud);

}  // namespace ferret::perception
