// The target detector (appendix D): SIFT keypoints of an object's image crop matched against
// the target's reference images, with Lowe's ratio test, one-to-one matches (the best match per
// reference keypoint) and a RANSAC homography check; the score grows with the homography's
// inliers, inliers / (inliers + half_score_inliers), and is 0 below min_inliers. The plain
// matched/all ratio is not used: texture-poor crops have few keypoints, and a few chance matches
// would give them a high ratio.
//
// A small crop (an object 30 px wide at 1.5 m) has too few keypoints for a homography, so a
// second cue scores its colours: the Bhattacharyya distance d between the hue-saturation
// histogram of the masked crop and of each reference image (their black background left out);
// colour = clamp(1 - (d - colour_low) / (colour_high - colour_low) , 0, 1) with the range
// mapped so that d = colour_mid gives 0.5. The colour cue counts only when SIFT's homography
// has fewer than half_score_inliers (SIFT alone scores below 0.5), and then at most
// colour_weight (0.8): colours are far less specific than a verified homography (on the real
// milk scene a white bottle cap comes within d = 0.41 of the carton), so colour never
// outweighs a SIFT match that scores 0.5, and needs a close histogram to reach 0.5.
#pragma once

#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "perception/image.h"

namespace ferret::perception {

struct SiftOptions {
  double ratio = 0.75;  // Lowe's ratio test
  int min_inliers = 6;
  // Inliers that give a score of 0.5 (the session's hit): more than min_inliers, so that a
  // homography at the bare minimum (two cups of one class share a few keypoints) is no hit.
  double half_score_inliers = 8.0;
  double ransac_reprojection = 5.0;  // pixels
  int min_crop_side = 96;            // smaller crops are upscaled to this before detection
  int max_features = 1500;
  // The colour cue; colour_weight 0 turns it off.
  double colour_weight = 0.8;
  double colour_mid = 0.45;   // Bhattacharyya distance scored 0.5
  double colour_span = 0.25;  // distance from colour_mid to a score of 0 or 1

  absl::Status Validate() const;
};

struct DetectionScore {
  double score = 0.0;            // in [0, 1]
  int keypoints = 0;             // in the crop
  int matches = 0;               // after the ratio test and one-to-one
  int inliers = 0;               // of the best reference image's homography
  double sift = 0.0;             // the SIFT part of the score
  double colour = 0.0;           // the colour part, before colour_weight
  double colour_distance = 1.0;  // the smallest Bhattacharyya distance to a reference
};

class SiftDetector {
 public:
  // INVALID_ARGUMENT for bad options, no images, or an image without any keypoint.
  static absl::StatusOr<std::unique_ptr<SiftDetector>> Create(const std::vector<Image>& targets,
                                                              const SiftOptions& options);
  ~SiftDetector();

  // Scores the part of `image` inside the rectangle (x, y, w, h), restricted to `mask` (one
  // byte per rectangle pixel, non-zero = the object's pixel) when it is not empty.
  // INVALID_ARGUMENT for a rectangle outside the image or a mask of the wrong size.
  absl::StatusOr<DetectionScore> Score(const Image& image, int x, int y, int w, int h,
                                       const std::vector<std::uint8_t>& mask) const;
  // The whole image.
  absl::StatusOr<DetectionScore> Score(const Image& image) const;

 private:
  struct Impl;
  explicit SiftDetector(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Scores an object seen at image `pixels` (indices v * width + u): the crop is their bounding
// rectangle grown by `pad`, the mask their pixels closed with a square of side 2 pad + 1 (grown
// by `pad`, then shrunk by it: the points of a fused map are sparser than the image's pixels,
// and the mask should fill the gaps between them without taking in the background around
// them). INVALID_ARGUMENT for no pixels or pixels outside the image.
absl::StatusOr<DetectionScore> ScorePixels(const SiftDetector& detector, const Image& image,
                                           const std::vector<int>& pixels, int pad);

}  // namespace ferret::perception
