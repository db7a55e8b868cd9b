// The optional semantic detector (appendix D): a YOLOv5 model exported to ONNX, run through
// OpenCV's dnn module. No model ships with Debian, so the path is configured by the user.
//
// The image is letterboxed to input_size x input_size (scaled to fit, padded with grey
// (114)); the network's output [1, N, 5 + classes] holds per row the box centre, width and
// height in input pixels, the objectness and the class scores. Rows whose objectness x best
// class score reaches `confidence` are kept, their boxes mapped back through the letterbox,
// and non-maximum suppression runs per class (OpenCV 4.6 has no batched NMS).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "perception/image.h"

namespace ferret::perception {

struct YoloOptions {
  std::string model_path;
  int input_size = 640;
  double confidence = 0.25;
  double nms_iou = 0.45;
  std::vector<std::string> class_names;  // index -> name; empty: COCO's 80 are not assumed

  absl::Status Validate() const;
};

struct SemanticDetection {
  int class_id = 0;
  double score = 0.0;                 // objectness x class score
  double x = 0, y = 0, w = 0, h = 0;  // image pixels, top-left corner and size
};

// The letterbox of an image into the network's square input.
struct Letterbox {
  double scale = 1.0;  // input pixels per image pixel
  double pad_x = 0.0;  // input pixels left of the scaled image
  double pad_y = 0.0;
  static Letterbox For(int width, int height, int input_size);
};

// Decodes a [1, N, 5 + C] output (row-major floats) into detections in image pixels, then
// suppresses per class. INVALID_ARGUMENT for an output of another shape.
absl::StatusOr<std::vector<SemanticDetection>> DecodeYolo(const std::vector<float>& output,
                                                          const std::vector<int>& shape,
                                                          const Letterbox& letterbox,
                                                          const YoloOptions& options);

// Per-class non-maximum suppression (cv::dnn::NMSBoxes on each class in turn).
std::vector<SemanticDetection> SuppressPerClass(const std::vector<SemanticDetection>& detections,
                                                double score_threshold, double iou_threshold);

class YoloDetector {
 public:
  // INVALID_ARGUMENT for bad options, a missing file or one OpenCV cannot load as ONNX.
  static absl::StatusOr<std::unique_ptr<YoloDetector>> Create(const YoloOptions& options);
  ~YoloDetector();

  // INVALID_ARGUMENT when the network's output is not a YOLOv5 head.
  absl::StatusOr<std::vector<SemanticDetection>> Detect(const Image& image) const;

 private:
  struct Impl;
  explicit YoloDetector(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ferret::perception
