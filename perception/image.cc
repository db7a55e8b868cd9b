#include "perception/image.h"

#include <fmt/format.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace ferret::perception {
namespace {

absl::Status CheckSize(int width, int height, const ImageLimits& limits) {
  if (width <= 0 || height <= 0 || width > limits.max_width || height > limits.max_height) {
    return absl::InvalidArgumentError(fmt::format("image is {}x{}, must be between 1x1 and {}x{}",
                                                  width, height, limits.max_width,
                                                  limits.max_height));
  }
  return absl::OkStatus();
}

Image FromMat(const cv::Mat& bgr) {
  Image out;
  out.width = bgr.cols;
  out.height = bgr.rows;
  out.bgr.resize(static_cast<std::size_t>(bgr.cols) * static_cast<std::size_t>(bgr.rows) * 3);
  cv::Mat dst(bgr.rows, bgr.cols, CV_8UC3, out.bgr.data());
  bgr.copyTo(dst);
  return out;
}

}  // namespace

absl::StatusOr<Image> DecodeImage(std::string_view data, ImageEncoding encoding, int width,
                                  int height, const ImageLimits& limits) {
  if (data.empty()) return absl::InvalidArgumentError("image data is empty");
  try {
    if (encoding == ImageEncoding::kPng || encoding == ImageEncoding::kJpeg) {
      const cv::Mat buffer(1, static_cast<int>(data.size()), CV_8UC1,
                           const_cast<char*>(data.data()));
      const cv::Mat decoded = cv::imdecode(buffer, cv::IMREAD_COLOR);
      if (decoded.empty()) {
        return absl::InvalidArgumentError(
            fmt::format("image data ({} bytes) is not a decodable {} file", data.size(),
                        encoding == ImageEncoding::kPng ? "PNG" : "JPEG"));
      }
      if (absl::Status s = CheckSize(decoded.cols, decoded.rows, limits); !s.ok()) return s;
      if ((width != 0 && width != decoded.cols) || (height != 0 && height != decoded.rows)) {
        return absl::InvalidArgumentError(fmt::format("image says {}x{} but decodes to {}x{}",
                                                      width, height, decoded.cols, decoded.rows));
      }
      return FromMat(decoded);
    }
    if (absl::Status s = CheckSize(width, height, limits); !s.ok()) return s;
    const int channels = encoding == ImageEncoding::kMono8 ? 1 : 3;
    const std::size_t expected =
        static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * channels;
    if (data.size() != expected) {
      return absl::InvalidArgumentError(
          fmt::format("raw image of {}x{} with {} channel(s) needs {} bytes, got {}", width, height,
                      channels, expected, data.size()));
    }
    const cv::Mat raw(height, width, channels == 1 ? CV_8UC1 : CV_8UC3,
                      const_cast<char*>(data.data()));
    cv::Mat bgr;
    switch (encoding) {
      case ImageEncoding::kMono8:
        cv::cvtColor(raw, bgr, cv::COLOR_GRAY2BGR);
        break;
      case ImageEncoding::kRgb8:
        cv::cvtColor(raw, bgr, cv::COLOR_RGB2BGR);
        break;
      default:
        bgr = raw;
        break;
    }
    return FromMat(bgr);
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(fmt::format("image could not be decoded: {}", e.what()));
  }
}

std::string EncodePng(const Image& image) {
  if (image.empty()) return {};
  try {
    const cv::Mat mat(image.height, image.width, CV_8UC3,
                      const_cast<std::uint8_t*>(image.bgr.data()));
    std::vector<std::uint8_t> out;
    if (!cv::imencode(".png", mat, out)) return {};
    return {out.begin(), out.end()};
  } catch (const cv::Exception&) {
    return {};
  }
}

}  // namespace ferret::perception
