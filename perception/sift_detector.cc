#include "perception/sift_detector.h"

#include <algorithm>
#include <mutex>

#include <fmt/format.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

namespace ferret::perception {

absl::Status SiftOptions::Validate() const {
  if (!(colour_weight >= 0 && colour_weight <= 1) || !(colour_span > 0)) {
    return absl::InvalidArgumentError(
        fmt::format("SiftOptions: colour_weight = {} (in [0, 1]), colour_span = {} (> 0)",
                    colour_weight, colour_span));
  }
  if (!(ratio > 0 && ratio < 1) || min_inliers < 4 || !(half_score_inliers > 0) ||
      !(ransac_reprojection > 0) || min_crop_side < 8 || max_features < 10) {
    return absl::InvalidArgumentError(fmt::format(
        "SiftOptions: ratio = {} (in (0, 1)), min_inliers = {} (>= 4), half_score_inliers = {} "
        "(> 0), ransac_reprojection = {} (> 0), min_crop_side = {} (>= 8), max_features = {} "
        "(>= 10)",
        ratio, min_inliers, half_score_inliers, ransac_reprojection, min_crop_side, max_features));
  }
  return absl::OkStatus();
}

struct SiftDetector::Impl {
  SiftOptions options;
  struct Reference {
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat descriptors;
    cv::Mat histogram;
  };
  std::vector<Reference> references;
  cv::Ptr<cv::SIFT> sift;
  mutable std::mutex mutex;  // cv::Feature2D instances are not documented as thread-safe

  static cv::Mat Gray(const Image& image) {
    const cv::Mat bgr(image.height, image.width, CV_8UC3,
                      const_cast<std::uint8_t*>(image.bgr.data()));
    cv::Mat gray;
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
    return gray;
  }

  // Hue-saturation histogram of the pixels of `bgr` under `mask` (all non-black pixels when
  // the mask is empty), normalised to sum 1.
  static cv::Mat Histogram(const cv::Mat& bgr, const cv::Mat& mask) {
    cv::Mat hsv;
    cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
    cv::Mat m = mask;
    if (m.empty()) {
      cv::Mat gray;
      cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
      m = gray > 8;
    }
    const int channels[] = {0, 1};
    const int bins[] = {30, 16};
    const float hue[] = {0, 180}, sat[] = {0, 256};
    const float* ranges[] = {hue, sat};
    cv::Mat hist;
    cv::calcHist(&hsv, 1, channels, m, hist, 2, bins, ranges);
    const double total = cv::sum(hist)[0];
    if (total > 0) hist /= total;
    return hist;
  }

  void ScoreColour(const cv::Mat& bgr, const cv::Mat& mask, DetectionScore* best) const {
    if (options.colour_weight <= 0 || best->inliers >= options.half_score_inliers) return;
    const cv::Mat h = Histogram(bgr, mask);
    if (cv::sum(h)[0] <= 0) return;
    for (const Reference& ref : references) {
      const double d = cv::compareHist(h, ref.histogram, cv::HISTCMP_BHATTACHARYYA);
      best->colour_distance = std::min(best->colour_distance, d);
    }
    best->colour = std::clamp(
        0.5 - 0.5 * (best->colour_distance - options.colour_mid) / options.colour_span, 0.0, 1.0);
    best->score = std::max(best->sift, best->colour * options.colour_weight);
  }

  DetectionScore Match(const cv::Mat& gray, const cv::Mat& mask) const {
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat descriptors;
    {
      std::lock_guard<std::mutex> lock(mutex);
      sift->detectAndCompute(gray, mask, keypoints, descriptors);
    }
    DetectionScore best;
    best.keypoints = static_cast<int>(keypoints.size());
    if (keypoints.size() < 4) return best;
    cv::BFMatcher matcher(cv::NORM_L2);
    for (const Reference& ref : references) {
      std::vector<std::vector<cv::DMatch>> knn;
      matcher.knnMatch(descriptors, ref.descriptors, knn, 2);
      // Ratio test, then one match per reference keypoint (the closest).
      std::vector<cv::DMatch> good;
      for (const auto& m : knn) {
        if (m.size() == 2 && m[0].distance < options.ratio * m[1].distance) good.push_back(m[0]);
      }
      std::sort(good.begin(), good.end(), [](const cv::DMatch& a, const cv::DMatch& b) {
        return a.trainIdx != b.trainIdx ? a.trainIdx < b.trainIdx : a.distance < b.distance;
      });
      good.erase(std::unique(good.begin(), good.end(),
                             [](const cv::DMatch& a, const cv::DMatch& b) {
                               return a.trainIdx == b.trainIdx;
                             }),
                 good.end());
      DetectionScore s;
      s.matches = static_cast<int>(good.size());
      if (s.matches >= options.min_inliers) {
        std::vector<cv::Point2f> src, dst;
        for (const cv::DMatch& m : good) {
          src.push_back(keypoints[static_cast<std::size_t>(m.queryIdx)].pt);
          dst.push_back(ref.keypoints[static_cast<std::size_t>(m.trainIdx)].pt);
        }
        cv::Mat inlier_mask;
        const cv::Mat hmat =
            cv::findHomography(src, dst, cv::RANSAC, options.ransac_reprojection, inlier_mask);
        if (!hmat.empty()) s.inliers = cv::countNonZero(inlier_mask);
      }
      if (s.inliers >= options.min_inliers) {
        s.score = s.inliers / (s.inliers + options.half_score_inliers);
      } else {
        s.inliers = std::min(s.inliers, s.matches);
      }
      if (s.score > best.score || (s.score == best.score && s.matches > best.matches)) best = s;
    }
    best.sift = best.score;
    best.keypoints = static_cast<int>(keypoints.size());
    return best;
  }
};

SiftDetector::SiftDetector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SiftDetector::~SiftDetector() = default;

absl::StatusOr<std::unique_ptr<SiftDetector>> SiftDetector::Create(
    const std::vector<Image>& targets, const SiftOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  if (targets.empty()) return absl::InvalidArgumentError("the detector needs a target image");
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  try {
    impl->sift = cv::SIFT::create(options.max_features);
    for (std::size_t i = 0; i < targets.size(); ++i) {
      const Image& t = targets[i];
      if (t.empty() || t.bgr.size() != static_cast<std::size_t>(t.width) * t.height * 3) {
        return absl::InvalidArgumentError(fmt::format("target image {} is empty or malformed", i));
      }
      Impl::Reference ref;
      impl->sift->detectAndCompute(Impl::Gray(t), cv::noArray(), ref.keypoints, ref.descriptors);
      ref.histogram = Impl::Histogram(
          cv::Mat(t.height, t.width, CV_8UC3, const_cast<std::uint8_t*>(t.bgr.data())), cv::Mat());
      if (ref.keypoints.size() < static_cast<std::size_t>(options.min_inliers)) {
        return absl::InvalidArgumentError(fmt::format(
            "target image {} ({}x{}) has {} SIFT keypoints, needs at least {}: it is too small "
            "or has too little texture",
            i, t.width, t.height, ref.keypoints.size(), options.min_inliers));
      }
      impl->references.push_back(std::move(ref));
    }
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(fmt::format("target images: OpenCV: {}", e.what()));
  }
  return std::unique_ptr<SiftDetector>(new SiftDetector(std::move(impl)));
}

absl::StatusOr<DetectionScore> SiftDetector::Score(const Image& image, int x, int y, int w, int h,
                                                   const std::vector<std::uint8_t>& mask) const {
  if (image.empty() ||
      image.bgr.size() != static_cast<std::size_t>(image.width) * image.height * 3) {
    return absl::InvalidArgumentError("image is empty or malformed");
  }
  if (x < 0 || y < 0 || w <= 0 || h <= 0 || x + w > image.width || y + h > image.height) {
    return absl::InvalidArgumentError(
        fmt::format("crop ({}, {}, {}x{}) is not inside the {}x{} image", x, y, w, h, image.width,
                    image.height));
  }
  if (!mask.empty() && mask.size() != static_cast<std::size_t>(w) * h) {
    return absl::InvalidArgumentError(
        fmt::format("crop mask has {} bytes for a {}x{} crop", mask.size(), w, h));
  }
  try {
    const cv::Rect rect(x, y, w, h);
    const cv::Mat colour = cv::Mat(image.height, image.width, CV_8UC3,
                                   const_cast<std::uint8_t*>(image.bgr.data()))(rect);
    cv::Mat gray = Impl::Gray(image)(rect).clone();
    cv::Mat m;
    if (!mask.empty()) {
      m = cv::Mat(h, w, CV_8UC1, const_cast<std::uint8_t*>(mask.data())).clone();
    }
    const cv::Mat colour_mask = m.empty() ? cv::Mat(h, w, CV_8UC1, cv::Scalar(255)) : m;
    const int side = std::min(w, h);
    if (side < impl_->options.min_crop_side) {
      const double f = static_cast<double>(impl_->options.min_crop_side) / side;
      cv::resize(gray, gray, cv::Size(), f, f, cv::INTER_LINEAR);
      if (!m.empty()) cv::resize(m, m, gray.size(), 0, 0, cv::INTER_NEAREST);
    }
    DetectionScore score = impl_->Match(gray, m);
    impl_->ScoreColour(colour, colour_mask, &score);
    return score;
  } catch (const cv::Exception& e) {
    return absl::InternalError(fmt::format("detector: OpenCV: {}", e.what()));
  }
}

absl::StatusOr<DetectionScore> SiftDetector::Score(const Image& image) const {
  return Score(image, 0, 0, image.width, image.height, {});
}

absl::StatusOr<DetectionScore> ScorePixels(const SiftDetector& detector, const Image& image,
                                           const std::vector<int>& pixels, int pad) {
  const int w = image.width, h = image.height;
  if (pixels.empty()) return absl::InvalidArgumentError("no pixels to score");
  int u0 = w, v0 = h, u1 = -1, v1 = -1;
  for (int p : pixels) {
    if (p < 0 || p >= w * h) {
      return absl::InvalidArgumentError(
          fmt::format("pixel {} is outside the {}x{} image", p, w, h));
    }
    u0 = std::min(u0, p % w);
    u1 = std::max(u1, p % w);
    v0 = std::min(v0, p / w);
    v1 = std::max(v1, p / w);
  }
  u0 = std::max(0, u0 - pad);
  v0 = std::max(0, v0 - pad);
  u1 = std::min(w - 1, u1 + pad);
  v1 = std::min(h - 1, v1 + pad);
  const int cw = u1 - u0 + 1, ch = v1 - v0 + 1;
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(cw) * ch, 0);
  for (int p : pixels) {
    const int pu = p % w - u0, pv = p / w - v0;
    for (int dv = -pad; dv <= pad; ++dv) {
      for (int du = -pad; du <= pad; ++du) {
        const int x = pu + du, y = pv + dv;
        if (x >= 0 && y >= 0 && x < cw && y < ch) mask[static_cast<std::size_t>(y) * cw + x] = 255;
      }
    }
  }
  // ... then shrunk back (a closing): the gaps between the points stay filled, but the mask no
  // longer reaches `pad` pixels past the object's outermost points into the background, which
  // on a small object is as many pixels as the object itself and hides its colours.
  if (pad > 0) {
    cv::Mat m(ch, cw, CV_8UC1, mask.data());
    cv::erode(m, m, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * pad + 1, 2 * pad + 1)),
              cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(255));
  }
  return detector.Score(image, u0, v0, cw, ch, mask);
}

}  // namespace ferret::perception
