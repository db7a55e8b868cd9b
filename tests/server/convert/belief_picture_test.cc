#include "server/convert/belief_picture.h"

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace ferret::server {
namespace {

std::string Pack(const std::vector<float>& v) {
  std::string out(v.size() * sizeof(float), '\0');
  std::memcpy(out.data(), v.data(), out.size());
  return out;
}

// A 1.0 x 0.5 m table at x in [0.5, 1.5], y in [-0.25, 0.25], 5 cm cells; two objects; three
// base poses in front of it, the robot at pose 1.
struct Fixture {
  v1::Belief belief;
  v1::Workspace workspace;
  Fixture() {
    v1::GridWorld* g = belief.mutable_grid();
    g->set_rows(10);
    g->set_cols(20);
    g->set_resolution(0.05);
    g->mutable_origin()->set_x(0.5);
    g->mutable_origin()->set_y(-0.25);
    std::vector<float> p(200, 0.0F);
    p[5 * 20 + 15] = 0.6F;  // the guess, around (1.275, 0.025)
    p[5 * 20 + 14] = 0.4F;
    g->set_probabilities(Pack(p));
    belief.set_sequence(7);
    belief.set_base_pose_index(1);
    for (int i = 0; i < 2; ++i) {
      v1::ObjectBelief* o = belief.add_objects();
      o->set_object_id(3 + i);
      o->mutable_box()->mutable_center()->set_x(0.8 + 0.4 * i);
      o->mutable_box()->mutable_center()->set_z(0.8);
      o->mutable_box()->mutable_extents()->set_x(0.1);
      o->mutable_box()->mutable_extents()->set_y(0.1);
      o->mutable_box()->mutable_extents()->set_z(0.2);
      o->set_target_probability(i == 0 ? 0.2 : 0.7);
    }
    v1::Furniture* table = workspace.add_furniture();
    table->set_name("table");
    table->mutable_box()->mutable_center()->set_x(1.0);
    table->mutable_box()->mutable_extents()->set_x(1.0);
    table->mutable_box()->mutable_extents()->set_y(0.5);
    table->mutable_box()->mutable_extents()->set_z(0.7);
    for (double y : {-0.6, 0.0, 0.6}) {
      v1::BasePose* b = workspace.add_base_poses();
      b->mutable_pose()->set_x(0.0);
      b->mutable_pose()->set_y(y);
    }
  }
};

cv::Mat Decode(const absl::StatusOr<std::string>& png) {
  EXPECT_TRUE(png.ok()) << png.status();
  if (!png.ok()) return {};
  const std::vector<std::uint8_t> bytes(png->begin(), png->end());
  return cv::imdecode(bytes, cv::IMREAD_COLOR);
}

// Pixels within `radius` of (x, y) within `tolerance` of `bgr` (sum over the channels).
int Near(const cv::Mat& img, cv::Point at, int radius, const cv::Vec3b& bgr, int tolerance = 40) {
  int n = 0;
  for (int y = std::max(0, at.y - radius); y < std::min(img.rows, at.y + radius); ++y) {
    for (int x = std::max(0, at.x - radius); x < std::min(img.cols, at.x + radius); ++x) {
      const cv::Vec3b& c = img.at<cv::Vec3b>(y, x);
      if (std::abs(c[0] - bgr[0]) + std::abs(c[1] - bgr[1]) + std::abs(c[2] - bgr[2]) < tolerance) {
        ++n;
      }
    }
  }
  return n;
}

int Count(const cv::Mat& img, const cv::Vec3b& bgr, int tolerance = 40) {
  return Near(img, {img.cols / 2, img.rows / 2}, std::max(img.cols, img.rows), bgr, tolerance);
}

TEST(BeliefPictureTest, AReadableMapEvenFromOnePixelPerCell) {
  Fixture f;
  const cv::Mat img = Decode(RenderBeliefPicture(f.belief, f.workspace, {}, 1));
  ASSERT_FALSE(img.empty());
  // The map (x from -0.12 to 1.62 m) is at least 480 pixels across, with room for the axes
  // and the colour bar.
  EXPECT_GE(img.cols, 480 + 56 + 96);
  EXPECT_GE(img.rows, 300);
  // The most likely object is outlined green, the robot's base pose filled red; the other two
  // poses are not.
  EXPECT_GT(Count(img, {0, 210, 0}), 20);
  EXPECT_GT(Count(img, {0, 0, 220}), 100);
  EXPECT_EQ(Count(img, {255, 230, 0}), 0) << "nothing is declared yet";
}

TEST(BeliefPictureTest, TheDeclaredObjectAndTheRobotsPoseAreMarkedWhereTheyAre) {
  Fixture f;
  v1::Action declare;
  declare.mutable_declare_target()->set_object_id(4);
  const cv::Mat img = Decode(RenderBeliefPicture(f.belief, f.workspace, declare, 1));
  ASSERT_FALSE(img.empty());
  EXPECT_GT(Count(img, {255, 230, 0}), 30);
  // Moving the robot to pose 2 moves the filled marker: the red pixels' mean y goes up (pose 2
  // has the larger map y, drawn higher).
  auto mean_red_y = [](const cv::Mat& m) {
    double sum = 0;
    int n = 0;
    for (int y = 0; y < m.rows; ++y) {
      for (int x = 0; x < m.cols; ++x) {
        const cv::Vec3b& c = m.at<cv::Vec3b>(y, x);
        if (c[2] > 180 && c[1] < 60 && c[0] < 60) sum += y, ++n;
      }
    }
    return n > 0 ? sum / n : -1.0;
  };
  const double at1 = mean_red_y(img);
  f.belief.set_base_pose_index(2);
  const double at2 = mean_red_y(Decode(RenderBeliefPicture(f.belief, f.workspace, declare, 1)));
  ASSERT_GT(at1, 0);
  ASSERT_GT(at2, 0);
  EXPECT_LT(at2, at1 - 50);
}

TEST(BeliefPictureTest, SeveralSupportLevelsGetAPanelEach) {
  Fixture f;
  const cv::Mat one = Decode(RenderBeliefPicture(f.belief, f.workspace, {}, 1));
  v1::GridWorld* g = f.belief.mutable_grid();
  for (double h : {0.3, 0.7}) {
    v1::GridLevel* level = g->add_levels();
    level->set_height(h);
    std::vector<float> p(200, 0.0F), odds(200, std::nanf(""));
    for (int i = 0; i < 100; ++i) odds[h < 0.5 ? i : 100 + i] = 0.0F;  // each covers half
    p[h < 0.5 ? 10 : 150] = 0.5F;
    level->set_probabilities(Pack(p));
    level->set_log_odds(Pack(odds));
  }
  const cv::Mat three = Decode(RenderBeliefPicture(f.belief, f.workspace, {}, 1));
  ASSERT_FALSE(three.empty());
  EXPECT_GT(three.cols, 2 * one.cols) << "three panels side by side";
  EXPECT_EQ(three.rows, one.rows);
  // Cells without the level are blue-grey (not a grey of anti-aliased ink).
  EXPECT_GT(Count(three, {222, 204, 186}, 8), 1000);
  EXPECT_LT(Count(one, {222, 204, 186}, 8), 100);  // a few anti-aliased edge pixels
}

TEST(BeliefPictureTest, AGridWhoseSizesDisagreeIsRefused) {
  Fixture f;
  f.belief.mutable_grid()->set_rows(11);
  EXPECT_EQ(RenderBeliefPicture(f.belief, f.workspace, {}, 1).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ferret::server
