#include "sim/render/texture.h"

#include <array>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "world/rng.h"

namespace ferret::sim {
namespace {

cv::Scalar RandomColour(world::Rng& rng, int lo, int hi) {
  auto c = [&] {
    return lo + static_cast<int>(rng.UniformInt(static_cast<std::uint32_t>(hi - lo)));
  };
  return {static_cast<double>(c()), static_cast<double>(c()), static_cast<double>(c())};
}

cv::Point RandomPoint(world::Rng& rng, int size) {
  return {static_cast<int>(rng.UniformInt(static_cast<std::uint32_t>(size))),
          static_cast<int>(rng.UniformInt(static_cast<std::uint32_t>(size)))};
}

constexpr std::array<const char*, 12> kWords = {"FERRET", "Oats",    "CEREAL", "tea",
                                                "42g",    "ZX-9",    "Milk",   "KOALA",
                                                "sugar",  "ORGANIC", "B12",    "Quartz"};

}  // namespace

perception::Image MakeTexture(std::uint64_t seed, TextureStyle style, int size) {
  world::Rng rng(seed * 0x9E3779B97F4A7C15ULL + 17);
  cv::Mat tex(size, size, CV_8UC3);
  if (style == TextureStyle::kPlain) {
    const cv::Scalar base = RandomColour(rng, 110, 170);
    tex.setTo(base);
    cv::Mat noise(size, size, CV_8UC3);
    cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(6));
    cv::Mat blurred;
    cv::GaussianBlur(noise, blurred, cv::Size(0, 0), 3.0);
    tex += blurred;
  } else {
    tex.setTo(RandomColour(rng, 30, 230));
    const int shapes = 18;
    for (int i = 0; i < shapes; ++i) {
      const cv::Scalar colour = RandomColour(rng, 0, 256);
      const int r =
          size / 24 + static_cast<int>(rng.UniformInt(static_cast<std::uint32_t>(size / 8)));
      switch (rng.UniformInt(4)) {
        case 0:
          cv::circle(tex, RandomPoint(rng, size), r, colour, cv::FILLED, cv::LINE_AA);
          break;
        case 1: {
          const cv::Point p = RandomPoint(rng, size);
          cv::rectangle(tex, p, p + cv::Point(r, 2 * r / 3), colour, cv::FILLED);
          break;
        }
        case 2:
          cv::line(tex, RandomPoint(rng, size), RandomPoint(rng, size), colour, 2 + r / 8,
                   cv::LINE_AA);
          break;
        default: {
          std::array<cv::Point, 3> tri = {RandomPoint(rng, size), RandomPoint(rng, size),
                                          RandomPoint(rng, size)};
          cv::fillConvexPoly(tex, tri.data(), 3, colour, cv::LINE_AA);
          break;
        }
      }
    }
    for (int i = 0; i < 2; ++i) {
      const std::string word = kWords[rng.UniformInt(static_cast<std::uint32_t>(kWords.size()))];
      const double scale = size / 110.0 * (0.8 + 0.6 * rng.Uniform01());
      cv::putText(tex, word, RandomPoint(rng, size), cv::FONT_HERSHEY_DUPLEX, scale,
                  RandomColour(rng, 0, 256), 1 + size / 64, cv::LINE_AA);
    }
  }
  perception::Image out;
  out.width = out.height = size;
  out.bgr.assign(tex.data, tex.data + static_cast<std::size_t>(size) * size * 3);
  return out;
}

}  // namespace ferret::sim
