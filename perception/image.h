// Image: the perception module's own 8-bit colour image (BGR, row-major), free of OpenCV so that
// headers stay light; the detector converts to cv::Mat inside its translation units.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"

namespace ferret::perception {

struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> bgr;  // width * height * 3 bytes

  bool empty() const { return width == 0 || height == 0; }
};

struct ImageLimits {
  int max_width = 8192;
  int max_height = 8192;
};

enum class ImageEncoding { kPng, kJpeg, kRgb8, kBgr8, kMono8 };

// Decodes `data` (a PNG or JPEG file, or raw pixels of `width` x `height`). For encoded images
// a non-zero width/height must match the decoded size. INVALID_ARGUMENT, naming the problem,
// for undecodable bytes, a raw size that disagrees with width * height * channels, or a size
// beyond `limits`. OpenCV errors never escape as exceptions.
absl::StatusOr<Image> DecodeImage(std::string_view data, ImageEncoding encoding, int width,
                                  int height, const ImageLimits& limits = {});

// The width and height an encoded PNG or JPEG file declares, read from its header before
// anything is decoded (a small file can declare a huge image). nullopt for data that is neither.
std::optional<std::pair<std::uint32_t, std::uint32_t>> DeclaredSize(std::string_view data);

// The image as a PNG file (for target images and tests). Empty on failure.
std::string EncodePng(const Image& image);

}  // namespace ferret::perception
