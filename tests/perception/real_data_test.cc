// Perception on real data shipped by Debian (fetched by the build into test-data/, never
// committed): python3-pcl's milk scene (an organized 640x480 Kinect frame) and opencv-doc's
// SIFT test images.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "perception/image.h"
#include "perception/pcd_io.h"
#include "perception/real_scene.h"
#include "perception/sift_detector.h"
#include "tests/perception/test_data.h"

namespace ferret::perception {
namespace {

using testing::RequireTestData;

std::string Read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(RealDataTest, MilkSceneHasItsSupportPlaneAndThreeObjects) {
  const std::string path = RequireTestData("milk_cartoon_all_small_clorox.pcd");
  ASSERT_FALSE(path.empty());
  auto cloud = LoadPcd(path);
  ASSERT_TRUE(cloud.ok()) << cloud.status();
  ASSERT_TRUE(cloud->organized());
  EXPECT_EQ(cloud->width, 640u);
  const RealSceneResult r = SegmentRealScene(*cloud, {});
  ASSERT_TRUE(r.status.ok()) << r.status;
  // The carton, the detergent and the bleach bottle stand 20 to 30 cm tall on the floor.
  int tall = 0;
  for (const auto& b : r.boxes) {
    if (b.extents.z() > 0.18 && b.extents.z() < 0.32 && b.extents.x() < 0.2 &&
        b.extents.y() < 0.2) {
      ++tall;
    }
  }
  EXPECT_EQ(tall, 3);
  EXPECT_GT(r.plane.inliers, 1000);
}

TEST(RealDataTest, MilkCartonCropPicksTheCartonAmongTheClusters) {
  const std::string scene_path = RequireTestData("milk_cartoon_all_small_clorox.pcd");
  const std::string milk_path = RequireTestData("milk.pcd");
  ASSERT_FALSE(scene_path.empty() || milk_path.empty());
  auto cloud = LoadPcd(scene_path);
  auto milk = LoadPcd(milk_path);
  ASSERT_TRUE(cloud.ok() && milk.ok());
  const RealSceneResult r = SegmentRealScene(*cloud, {});
  ASSERT_TRUE(r.status.ok());
  const int carton = MatchClusterByShape(r, *milk);
  ASSERT_GE(carton, 0);
  // With both cues the carton scores highest; SIFT alone accepts the carton and nothing else
  // (the colour cue, meant for crops too small for SIFT, is less specific on real objects).
  const Image reference = ClusterCrop(r, carton, 0.8, 10.0);
  SiftOptions sift_only;
  sift_only.colour_weight = 0.0;
  for (const SiftOptions& options : {SiftOptions{}, sift_only}) {
    auto detector = SiftDetector::Create({reference}, options);
    ASSERT_TRUE(detector.ok()) << detector.status();
    int best = -1;
    double best_score = -1.0;
    for (int k = 0; k < static_cast<int>(r.clusters.size()); ++k) {
      auto s =
          ScorePixels(**detector, r.image, r.Pixels(r.clusters[static_cast<std::size_t>(k)]), 3);
      ASSERT_TRUE(s.ok()) << s.status();
      if (s->score > best_score) {
        best_score = s->score;
        best = k;
      }
      if (options.colour_weight == 0.0 && k != carton) {
        EXPECT_LT(s->score, 0.5) << "cluster " << k;
      }
    }
    EXPECT_EQ(best, carton);
    EXPECT_GE(best_score, 0.8);
  }
}

// Real JPEG files (opencv-doc's examples: baseline and progressive, of many sizes) get past the
// header check that reads their declared size before decoding, and decode.
TEST(RealDataTest, RealJpegFilesDeclareTheirSizeAndDecode) {
  const char* root = std::getenv("FERRET_TEST_DATA");
  ASSERT_NE(root, nullptr);
  int decoded = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(root)) {
    if (entry.path().extension() != ".jpg" || decoded >= 60) continue;
    auto image =
        DecodeImage(Read(entry.path().string()), ImageEncoding::kJpeg, 0, 0, {16384, 16384});
    ASSERT_TRUE(image.ok()) << entry.path() << ": " << image.status();
    EXPECT_GT(image->width, 0);
    ++decoded;
  }
  EXPECT_GE(decoded, 20);
}

TEST(RealDataTest, SiftFindsTheBoxInTheSceneAndRejectsAnUnrelatedImage) {
  const std::string box_path = RequireTestData("box.png");
  const std::string scene_path = RequireTestData("box_in_scene.png");
  ASSERT_FALSE(box_path.empty() || scene_path.empty());
  auto box = DecodeImage(Read(box_path), ImageEncoding::kPng, 0, 0);
  auto scene = DecodeImage(Read(scene_path), ImageEncoding::kPng, 0, 0);
  ASSERT_TRUE(box.ok() && scene.ok());
  auto detector = SiftDetector::Create({*box}, {});
  ASSERT_TRUE(detector.ok()) << detector.status();
  auto found = detector->get()->Score(*scene);
  ASSERT_TRUE(found.ok());
  EXPECT_GE(found->score, 0.8);
  EXPECT_GE(found->inliers, 20);
  // The milk scene's colour image shows no such box.
  auto cloud = LoadPcd(RequireTestData("milk_cartoon_all_small_clorox.pcd"));
  ASSERT_TRUE(cloud.ok());
  auto unrelated = detector->get()->Score(ColourImage(*cloud));
  ASSERT_TRUE(unrelated.ok());
  EXPECT_LT(unrelated->score, 0.5);
}

TEST(RealDataTest, MissingOrCorruptPcdIsAClearError) {
  EXPECT_EQ(LoadPcd("/nonexistent/x.pcd").status().code(), absl::StatusCode::kNotFound);
  const std::string bad = ::testing::TempDir() + "/bad.pcd";
  std::ofstream(bad) << "# .PCD v0.7\nFIELDS x y\nnonsense";
  EXPECT_FALSE(LoadPcd(bad).ok());
}

}  // namespace
}  // namespace ferret::perception
