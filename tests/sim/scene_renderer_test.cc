#include "sim/render/scene_renderer.h"

#include <cmath>
#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>

#include "sim/scene_yaml.h"

namespace ferret::sim {
namespace {

Scene LoadSuiteScene(const std::string& name) {
  auto scene = sim::LoadSceneFile(std::string(FERRET_SOURCE_DIR) + "/scenes/" + name + ".yaml");
  EXPECT_TRUE(scene.ok()) << scene.status();
  return *scene;
}

int CountLabel(const RenderedFrame& f, int label) {
  return static_cast<int>(std::count(f.labels.begin(), f.labels.end(), label));
}

void MaybeDump(const RenderedFrame& f, const std::string& name) {
  if (const char* dir = std::getenv("FERRET_RENDER_DUMP")) {
    std::ofstream(std::string(dir) + "/" + name + ".png", std::ios::binary)
        << perception::EncodePng(f.image);
  }
}

TEST(SceneRendererTest, FrameHasTheCameraSizeAndShowsTheVisibleObjects) {
  const sim::Scene scene = LoadSuiteScene("table_4");
  auto renderer = SceneRenderer::Create(scene, {});
  ASSERT_TRUE(renderer.ok()) << renderer.status();
  const world::Camera camera = scene.workspace.CameraAt(scene.workspace.initial);
  const RenderedFrame f = (*renderer)->Render(camera, {}, nullptr);
  MaybeDump(f, "table_4_initial");
  ASSERT_EQ(f.image.width, 640);
  ASSERT_EQ(f.image.height, 480);
  ASSERT_EQ(f.cloud.points.size(), 640u * 480u);
  EXPECT_TRUE(f.cloud.organized());
  EXPECT_GT(CountLabel(f, kPixelFurniture), 10000);
  EXPECT_GT(CountLabel(f, kPixelFloor), 1000);
  // The cereal box (index 1) stands in front of the cup and is in plain view.
  EXPECT_GT(CountLabel(f, 1), 500);
}

TEST(SceneRendererTest, DepthMatchesTheGeometryWithoutNoise) {
  const sim::Scene scene = LoadSuiteScene("table_4");
  auto renderer = SceneRenderer::Create(scene, {});
  ASSERT_TRUE(renderer.ok());
  const world::Camera camera = scene.workspace.CameraAt(scene.workspace.initial);
  const RenderedFrame f = (*renderer)->Render(camera, {}, nullptr);
  // Every table pixel lies on the table's surface: inside the box, on one of its faces.
  const world::Box& table = scene.workspace.furniture[0].box;
  int checked = 0;
  for (std::size_t i = 0; i < f.labels.size(); i += 97) {
    if (f.labels[i] != kPixelFurniture || !std::isfinite(f.cloud.points[i].x())) continue;
    const Eigen::Vector3d p = camera.camera_to_map() * f.cloud.points[i].cast<double>();
    const Eigen::Vector3d q = table.ToBox(p).cwiseAbs() - table.extents / 2.0;
    EXPECT_NEAR(q.maxCoeff(), 0.0, 1e-4) << "pixel " << i;
    ++checked;
  }
  EXPECT_GT(checked, 50);
}

TEST(SceneRendererTest, NoiseGrowsWithDepthAndRemovedObjectsDisappear) {
  const sim::Scene scene = LoadSuiteScene("table_4");
  auto renderer = SceneRenderer::Create(scene, {});
  ASSERT_TRUE(renderer.ok());
  const world::Camera camera = scene.workspace.CameraAt(scene.workspace.initial);
  world::Rng rng(3);
  const RenderedFrame clean = (*renderer)->Render(camera, {}, nullptr);
  const RenderedFrame noisy = (*renderer)->Render(camera, {}, &rng);
  double near_sq = 0, far_sq = 0;
  int near_n = 0, far_n = 0;
  for (std::size_t i = 0; i < clean.labels.size(); ++i) {
    if (!std::isfinite(clean.cloud.points[i].z()) || !std::isfinite(noisy.cloud.points[i].z())) {
      continue;
    }
    const double z = clean.cloud.points[i].z(), dz = noisy.cloud.points[i].z() - z;
    if (z < 1.2) {
      near_sq += dz * dz;
      ++near_n;
    } else if (z > 2.0) {
      far_sq += dz * dz;
      ++far_n;
    }
  }
  ASSERT_GT(near_n, 100);
  ASSERT_GT(far_n, 100);
  EXPECT_GT(std::sqrt(far_sq / far_n), 1.5 * std::sqrt(near_sq / near_n));

  std::vector<bool> present(scene.objects.size(), true);
  present[1] = false;  // the cereal box is put away
  const RenderedFrame removed = (*renderer)->Render(camera, present, nullptr);
  EXPECT_EQ(CountLabel(removed, 1), 0);
  EXPECT_GT(CountLabel(removed, 0), CountLabel(clean, 0));  // more of the cup shows
}

TEST(SceneRendererTest, TargetImagesShowTheTargetAlone) {
  const sim::Scene scene = LoadSuiteScene("table_4");
  auto renderer = SceneRenderer::Create(scene, {});
  ASSERT_TRUE(renderer.ok());
  const auto images = (*renderer)->TargetImages(4, 0.45);
  ASSERT_EQ(images.size(), 4u);
  for (const perception::Image& im : images) {
    EXPECT_GT(im.width, 40);
    EXPECT_GT(im.height, 60);
    EXPECT_EQ(im.bgr.size(), static_cast<std::size_t>(im.width) * im.height * 3);
  }
  // A 3.5 x 5 cm eraser is photographed closer (it was 54 x 52 pixels from 0.45 m, too few for
  // SIFT): its largest side spans kMinTargetPixels, less what the view foreshortens.
  auto small = SceneRenderer::Create(LoadSuiteScene("eraser"), {});
  ASSERT_TRUE(small.ok());
  for (const perception::Image& im : (*small)->TargetImages(4, 0.45)) {
    EXPECT_GE(std::max(im.width, im.height), 0.8 * SceneRenderer::kMinTargetPixels) << im.width;
  }
}

TEST(SceneRendererTest, RefusesBadOptions) {
  RenderOptions o;
  o.texture_size = 4;
  EXPECT_EQ(SceneRenderer::Create(LoadSuiteScene("table_2"), o).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ferret::sim
