// The semantic detector: letterbox geometry, decoding of a YOLOv5 head and per-class NMS on
// constructed tensors, and the ONNX loading path on a model from Debian's libonnx-testdata.
#include "perception/yolo_detector.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

namespace ferret::perception {
namespace {

// One output row: centre, size (input pixels), objectness, class scores.
void AddRow(std::vector<float>& out, float cx, float cy, float w, float h, float obj,
            std::vector<float> classes) {
  out.insert(out.end(), {cx, cy, w, h, obj});
  out.insert(out.end(), classes.begin(), classes.end());
}

TEST(YoloTest, LetterboxFitsAndCentresTheImage) {
  const Letterbox l = Letterbox::For(640, 480, 640);
  EXPECT_DOUBLE_EQ(l.scale, 1.0);
  EXPECT_DOUBLE_EQ(l.pad_x, 0.0);
  EXPECT_DOUBLE_EQ(l.pad_y, 80.0);
  const Letterbox m = Letterbox::For(1280, 720, 640);
  EXPECT_DOUBLE_EQ(m.scale, 0.5);
  EXPECT_DOUBLE_EQ(m.pad_y, (640 - 360) / 2.0);
}

TEST(YoloTest, DecodesBoxesBackToImagePixelsAndSuppressesPerClass) {
  YoloOptions o;
  std::vector<float> out;
  // Two overlapping detections of class 0, one of class 1 on the same spot, one too weak.
  AddRow(out, 320, 320, 100, 50, 0.9f, {0.9f, 0.1f});
  AddRow(out, 324, 322, 100, 50, 0.8f, {0.9f, 0.1f});
  AddRow(out, 320, 320, 100, 50, 0.9f, {0.1f, 0.8f});
  AddRow(out, 100, 100, 20, 20, 0.1f, {0.9f, 0.1f});
  const Letterbox l = Letterbox::For(1280, 720, 640);  // scale 0.5, pad_y 140
  auto d = DecodeYolo(out, {1, 4, 7}, l, o);
  ASSERT_TRUE(d.ok()) << d.status();
  ASSERT_EQ(d->size(), 2u);
  const SemanticDetection& best = (*d)[0];
  EXPECT_EQ(best.class_id, 0);
  EXPECT_NEAR(best.score, 0.81, 1e-6);
  EXPECT_NEAR(best.w, 200.0, 1e-4);
  EXPECT_NEAR(best.h, 100.0, 1e-4);
  EXPECT_NEAR(best.x, 640.0 - 100.0, 1e-4);                 // centre (320 - 0) / 0.5 = 640
  EXPECT_NEAR(best.y, (320.0 - 140.0) / 0.5 - 50.0, 1e-4);  // centre 360
  EXPECT_EQ((*d)[1].class_id, 1);
}

TEST(YoloTest, RefusesOutputsThatAreNoYoloHead) {
  EXPECT_EQ(DecodeYolo(std::vector<float>(12, 0.f), {1, 12}, {}, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodeYolo(std::vector<float>(10, 0.f), {1, 2, 7}, {}, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

std::string Find(const std::string& relative) {
  const char* root = std::getenv("FERRET_TEST_DATA");
  if (root == nullptr) return {};
  std::error_code ec;
  for (auto it = std::filesystem::recursive_directory_iterator(root, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
    if (it->path().string().ends_with(relative)) return it->path().string();
  }
  return {};
}

TEST(YoloTest, LoadsAnOnnxModelAndRefusesWhatIsNotOne) {
  YoloOptions o;
  o.model_path = Find("node/test_relu/model.onnx");
  ASSERT_FALSE(o.model_path.empty()) << "libonnx-testdata's test_relu model not under "
                                        "$FERRET_TEST_DATA (scripts/fetch-test-data.sh)";
  auto detector = YoloDetector::Create(o);
  ASSERT_TRUE(detector.ok()) << detector.status();
  // A ReLU is no YOLO head: running it on an image is a clear error, not a crash.
  Image im;
  im.width = 64;
  im.height = 48;
  im.bgr.assign(std::size_t{64} * 48 * 3, 100);
  EXPECT_EQ((*detector)->Detect(im).status().code(), absl::StatusCode::kInvalidArgument);

  const std::string fake = ::testing::TempDir() + "/not_a_model.onnx";
  std::ofstream(fake) << "this is not protobuf";
  o.model_path = fake;
  EXPECT_EQ(YoloDetector::Create(o).status().code(), absl::StatusCode::kInvalidArgument);
  o.model_path = "/nonexistent/model.onnx";
  EXPECT_EQ(YoloDetector::Create(o).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ferret::perception
