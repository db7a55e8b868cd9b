#include "perception/image.h"

#include <cstdint>
#include <optional>
#include <string_view>
#include <utility>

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

std::uint32_t BigEndian(std::string_view d, std::size_t at, int bytes) {
  std::uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | static_cast<unsigned char>(d[at + i]);
  return v;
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

std::optional<std::pair<std::uint32_t, std::uint32_t>> DeclaredSize(std::string_view d) {
  constexpr std::string_view kPng = "\x89PNG\r\n\x1a\n";
  if (d.substr(0, kPng.size()) == kPng) {
    // The first chunk is IHDR: length, "IHDR", width, height (big-endian).
    if (d.size() < 24 || d.substr(12, 4) != "IHDR") return std::nullopt;
    return std::make_pair(BigEndian(d, 16, 4), BigEndian(d, 20, 4));
  }
  if (d.size() < 4 || static_cast<unsigned char>(d[0]) != 0xFF ||
      static_cast<unsigned char>(d[1]) != 0xD8) {
    return std::nullopt;
  }
  // JPEG: walk the marker segments to the first start-of-frame (SOF0..SOF15 but DHT, JPG,
  // DAC): length, precision, height, width.
  std::size_t at = 2;
  while (at + 4 <= d.size()) {
    if (static_cast<unsigned char>(d[at]) != 0xFF) return std::nullopt;
    const auto marker = static_cast<unsigned char>(d[at + 1]);
    if (marker == 0xFF) {  // fill byte
      ++at;
      continue;
    }
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD8)) {  // no length
      at += 2;
      continue;
    }
    const std::uint32_t length = BigEndian(d, at + 2, 2);
    if (length < 2) return std::nullopt;
    if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC) {
      if (at + 9 > d.size()) return std::nullopt;
      return std::make_pair(BigEndian(d, at + 7, 2), BigEndian(d, at + 5, 2));
    }
    if (marker == 0xDA || marker == 0xD9) return std::nullopt;  // scan data before any frame
    at += 2 + length;
  }
  return std::nullopt;
}

absl::StatusOr<Image> DecodeImage(std::string_view data, ImageEncoding encoding, int width,
                                  int height, const ImageLimits& limits) {
  if (data.empty()) return absl::InvalidArgumentError("image data is empty");
  try {
    if (encoding == ImageEncoding::kPng || encoding == ImageEncoding::kJpeg) {
      // The size is checked before decoding: a 783 KB PNG once decoded to 16384^2 pixels
      // (+800 MB, 4.6 s) before it was refused.
      const auto declared = DeclaredSize(data);
      if (!declared) {
        return absl::InvalidArgumentError(fmt::format(
            "image data ({} bytes) is not a PNG or JPEG file (no PNG signature and IHDR, no JPEG "
            "frame header)",
            data.size()));
      }
      if (declared->first > static_cast<std::uint32_t>(limits.max_width) ||
          declared->second > static_cast<std::uint32_t>(limits.max_height)) {
        return absl::InvalidArgumentError(fmt::format("image declares {}x{}, at most {}x{}",
                                                      declared->first, declared->second,
                                                      limits.max_width, limits.max_height));
      }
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
