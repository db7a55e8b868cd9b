// The perception stages on rendered frames with known truth, and the pipeline's bad-input
// behaviour.
#include "perception/pipeline.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>

#include <gtest/gtest.h>

#include "perception/fusion.h"
#include "perception/image.h"
#include "perception/object_box.h"
#include "perception/registration.h"
#include "perception/segmentation.h"
#include "perception/sift_detector.h"
#include "sim/render/scene_renderer.h"
#include "sim/scene_yaml.h"
#include "world/byte_codec.h"

namespace ferret::perception {
namespace {

sim::Scene Suite(const std::string& name) {
  auto scene = sim::LoadSceneFile(std::string(FERRET_SOURCE_DIR) + "/scenes/" + name + ".yaml");
  EXPECT_TRUE(scene.ok()) << scene.status();
  return *scene;
}

struct Rendered {
  sim::Scene scene;
  std::unique_ptr<sim::SceneRenderer> renderer;
  world::Camera camera;
  Frame frame;
  Pose2D truth;
};

// `taken`: names of objects the robot has taken away (not rendered).
Rendered RenderAt(const std::string& name, world::Configuration c, std::uint64_t seed = 1,
                  const std::vector<std::string>& taken = {}) {
  Rendered r;
  r.scene = Suite(name);
  r.renderer = *sim::SceneRenderer::Create(r.scene, {});
  r.camera = r.scene.workspace.CameraAt(c);
  world::Rng rng(seed);
  std::vector<bool> present;
  for (const sim::SceneObject& o : r.scene.objects) {
    present.push_back(std::find(taken.begin(), taken.end(), o.name) == taken.end());
  }
  sim::RenderedFrame f = r.renderer->Render(r.camera, present, &rng);
  const world::BasePose& b = r.scene.workspace.base_poses[static_cast<std::size_t>(c.base)];
  r.truth = {b.x, b.y, b.yaw};
  r.frame.cloud = std::move(f.cloud);
  r.frame.image = std::move(f.image);
  r.frame.intrinsics = r.scene.workspace.robot.camera;
  r.frame.camera_in_base = r.truth.ToIsometry().inverse() * r.camera.camera_to_map();
  r.frame.base_estimate = r.truth;
  return r;
}

std::vector<Eigen::Vector3d> MapPoints(const Rendered& r) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : r.frame.cloud.points) {
    if (p.allFinite()) out.push_back(r.camera.camera_to_map() * p.cast<double>());
  }
  return out;
}

// A rendered frame as registration takes it: its points in the base frame (2 cm voxels), the
// furniture's boxes, and a reported pose 3.5 cm and 5 degrees off the truth.
struct RegistrationInput {
  std::vector<Eigen::Vector3d> points;
  std::vector<world::Box> furniture;
  Pose2D wrong;
};

RegistrationInput ForRegistration(const Rendered& r) {
  RegistrationInput in;
  std::vector<Eigen::Vector3d> in_base;
  for (const auto& p : r.frame.cloud.points) {
    if (p.allFinite()) in_base.push_back(r.frame.camera_in_base * p.cast<double>());
  }
  in.points = Downsample(in_base, 0.02);
  for (const auto& f : r.scene.workspace.furniture) {
    for (const auto& b : f.OccluderBoxes()) in.furniture.push_back(b);
  }
  in.wrong = {r.truth.x + 0.035, r.truth.y - 0.035, r.truth.yaw + 5.0 * std::numbers::pi / 180};
  return in;
}

TEST(RegistrationTest, RemovesAnInjectedBaseError) {
  Rendered r = RenderAt("table_4", {1, 0, 0});  // front_left: table front and side in view
  const RegistrationInput in = ForRegistration(r);
  const RegistrationResult result = RegisterToMap(in.points, in.furniture, true, in.wrong, {});
  ASSERT_TRUE(result.converged);
  EXPECT_LT(std::hypot(result.pose.x - r.truth.x, result.pose.y - r.truth.y), 0.01);
  EXPECT_LT(std::abs(result.pose.yaw - r.truth.yaw) * 180 / std::numbers::pi, 1.0);
  EXPECT_GT(result.fitness, 0.8);
}

TEST(RegistrationTest, ReportsAViewThatCannotFixThePose) {
  // Looking at an empty floor from far above nothing constrains x, y or yaw.
  std::vector<Eigen::Vector3d> floor;
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 40; ++j) floor.emplace_back(0.05 * i, 0.05 * j, 0.0);
  }
  const world::Box table{Eigen::Vector3d(10, 10, 0.35), 0.0, Eigen::Vector3d(0.8, 1.2, 0.7)};
  const Pose2D start{0.1, 0.2, 0.3};
  const RegistrationResult result = RegisterToMap(floor, {table}, true, start, {});
  EXPECT_FALSE(result.converged);
  EXPECT_DOUBLE_EQ(result.pose.x, start.x);
  EXPECT_DOUBLE_EQ(result.pose.yaw, start.yaw);
}

TEST(RegistrationTest, AViewOfOneFaceCorrectsTheDirectionsItObserves) {
  // From table_12's front pose the objects hide the table's sides: its front face fixes x
  // and yaw, not y. The yaw error (5 degrees, 9 cm at the table) is removed, y keeps the
  // reported error.
  Rendered r = RenderAt("table_12", {0, 0, 0});
  const RegistrationInput in = ForRegistration(r);
  const RegistrationResult result = RegisterToMap(in.points, in.furniture, true, in.wrong, {});
  EXPECT_FALSE(result.converged);
  EXPECT_EQ(result.observed_directions, 2);
  EXPECT_LT(std::abs(result.pose.x - r.truth.x), 0.01);
  EXPECT_LT(std::abs(result.pose.yaw - r.truth.yaw) * 180 / std::numbers::pi, 1.0);
  EXPECT_NEAR(result.pose.y - r.truth.y, -0.035, 0.01);
  RegistrationOptions keep;
  keep.correct_observed_directions = false;  // the reported pose as it came
  const RegistrationResult kept = RegisterToMap(in.points, in.furniture, true, in.wrong, keep);
  EXPECT_DOUBLE_EQ(kept.pose.yaw, in.wrong.yaw);
}

TEST(FusionTest, CarvesWhatTheViewSeesThroughAndStaysWithinItsBudget) {
  Rendered r = RenderAt("table_2", {0, 0, 0});
  FusionOptions options;
  VoxelMap map(options);
  // A phantom object in front of the table, where the camera sees the table top behind it.
  std::vector<Eigen::Vector3d> phantom;
  phantom.reserve(10);
  for (int i = 0; i < 10; ++i) phantom.emplace_back(0.9 + 0.005 * i, 0.0, 0.9);
  map.Insert(phantom, {});
  ASSERT_EQ(map.size(), 10u);
  EXPECT_EQ(map.Carve(r.camera, r.frame.cloud), 10u);
  options.max_voxels = 100;
  VoxelMap small(options);
  EXPECT_GT(small.Insert(MapPoints(r), {}), 0u);
  EXPECT_EQ(small.size(), 100u);
  EXPECT_TRUE(small.saturated());
  VoxelMap copy(options);
  ASSERT_TRUE(copy.Deserialize(small.Serialize()).ok());
  EXPECT_EQ(copy.size(), small.size());
  EXPECT_FALSE(copy.Deserialize("garbage").ok());
}

// An object picked away takes exactly the voxels whose centroid is in its box (plus the
// margin) with it, yawed or not, small or larger than the whole map; a copy of the map through
// its bytes then holds the voxels in the same order as the original, and keeps doing so as both
// go on (segmentation reads them in that order: a restore re-executes it).
TEST(FusionTest, AnObjectTakenAwayTakesExactlyTheVoxelsInItsBox) {
  Rendered r = RenderAt("table_4", {3, 0, 1});
  ASSERT_FALSE(r.scene.objects.empty());
  std::vector<world::Box> boxes;
  for (const sim::SceneObject& o : r.scene.objects) boxes.push_back(o.box);
  world::Box yawed = r.scene.objects[0].box;
  yawed.yaw += 0.7;
  yawed.extents *= 2.0;
  boxes.push_back(yawed);
  world::Box everything;
  everything.center = {1.0, 0.0, 0.5};
  everything.extents = {20.0, 20.0, 20.0};
  boxes.push_back(everything);
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    VoxelMap map(FusionOptions{});
    map.Insert(MapPoints(r), {});
    ASSERT_GT(map.size(), 1000u);
    const double margin = 0.0025;
    std::vector<Eigen::Vector3d> kept;
    for (const Eigen::Vector3d& p : map.Points()) {
      if (!boxes[i].Contains(p, margin)) kept.push_back(p);
    }
    VoxelMap copy(FusionOptions{});
    const std::string bytes = map.Serialize();
    // A snapshot writes the size before the bytes it streams.
    EXPECT_EQ(map.SerializedSize(), bytes.size());
    ASSERT_TRUE(copy.Deserialize(bytes).ok());
    ASSERT_EQ(copy.Points(), map.Points());
    const std::size_t before = map.size();
    EXPECT_EQ(map.EraseInside(boxes[i], margin), before - kept.size()) << "box " << i;
    std::vector<Eigen::Vector3d> left = map.Points();
    const auto lexicographic = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
      return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
    };
    std::sort(left.begin(), left.end(), lexicographic);
    std::sort(kept.begin(), kept.end(), lexicographic);
    EXPECT_EQ(left, kept) << "box " << i;
    copy.EraseInside(boxes[i], margin);
    EXPECT_EQ(copy.Points(), map.Points()) << "box " << i;
    // New voxels and old ones in both, in the same order.
    std::vector<Eigen::Vector3d> more = MapPoints(r);
    for (Eigen::Vector3d& p : more) p.z() += 0.0123;
    map.Insert(more, {});
    copy.Insert(more, {});
    EXPECT_EQ(copy.Points(), map.Points()) << "box " << i;
  }
}

TEST(SegmentationTest, FindsEachObjectOnTheTableWithAnAccurateBox) {
  // From the left pose with the lift up every object of table_4 is in view.
  Rendered r = RenderAt("table_4", {3, 0, 1});
  auto clusters = SegmentObjects(MapPoints(r), r.scene.workspace, {});
  ASSERT_TRUE(clusters.ok()) << clusters.status();
  int matched = 0;
  for (const sim::SceneObject& o : r.scene.objects) {
    for (const Cluster& c : *clusters) {
      const world::Box box = FitBox(c.points, c.support_height);
      if ((box.center - o.box.center).head<2>().norm() > 0.04) continue;
      ++matched;
      EXPECT_NEAR(box.extents.z(), o.box.extents.z(), 0.015) << o.name;
      EXPECT_NEAR(c.support_height, 0.7, 0.005) << o.name;
    }
  }
  EXPECT_GE(matched, 3);
  EXPECT_LE(clusters->size(), r.scene.objects.size());
}

// On a shelf each board's objects stand on that board. The upper boards' pass once dropped
// every point below them, so nothing on a lower board ever became an object.
TEST(SegmentationTest, FindsObjectsOnEveryShelfBoard) {
  // From the far pose, head centre, lift low (the lower boards) and high (the top board).
  std::map<std::string, int> found;  // object name: the board it was found standing on
  int phantoms = 0;
  for (const world::Configuration c : {world::Configuration{0, 0, 0}, {0, 0, 1}}) {
    Rendered r = RenderAt("shelf_3", c);
    auto clusters = SegmentObjects(MapPoints(r), r.scene.workspace, {});
    ASSERT_TRUE(clusters.ok()) << clusters.status();
    const std::vector<double>& levels = r.scene.workspace.furniture[0].shelf_levels;
    // Every cluster is (part of) an object: its points lie in some object's box.
    for (const Cluster& cluster : *clusters) {
      int inside = 0;
      for (const Eigen::Vector3d& p : cluster.points) {
        for (const sim::SceneObject& o : r.scene.objects) {
          if (o.box.Contains(p, 0.02)) {
            ++inside;
            break;
          }
        }
      }
      phantoms += 2 * inside < static_cast<int>(cluster.points.size()) ? 1 : 0;
    }
    for (const sim::SceneObject& o : r.scene.objects) {
      for (const Cluster& cluster : *clusters) {
        const world::Box box = FitBox(cluster.points, cluster.support_height);
        // In 3D: the boards stand objects above one another.
        if ((box.center - o.box.center).head<2>().norm() > 0.04 ||
            std::abs(box.center.z() - o.box.center.z()) > 0.05) {
          continue;
        }
        const double bottom = o.box.center.z() - o.box.extents.z() / 2;
        EXPECT_NEAR(cluster.support_height, bottom, 0.01) << o.name;
        for (std::size_t k = 0; k < levels.size(); ++k) {
          if (std::abs(bottom - levels[k]) < 1e-3) found[o.name] = static_cast<int>(k);
        }
      }
    }
  }
  int on_board[3] = {0, 0, 0};
  for (const auto& [name, board] : found) ++on_board[board];
  EXPECT_EQ(phantoms, 0) << "clusters with no object near them (a board's front edge?)";
  EXPECT_GE(on_board[0], 2);  // the lowest board's front objects
  EXPECT_GE(on_board[1], 2);
  EXPECT_GE(on_board[2], 1);
}

// A 70 cm board standing on the table is one object, wider than any gripper: clustering it
// again at half the tolerance once broke it into slivers the planner believed it could take.
TEST(SegmentationTest, AWideBoardIsOneObject) {
  Rendered r = RenderAt("heavy_wall", {0, 0, 1});  // front pose, lift high
  auto clusters = SegmentObjects(MapPoints(r), r.scene.workspace, {});
  ASSERT_TRUE(clusters.ok()) << clusters.status();
  const auto board = std::find_if(r.scene.objects.begin(), r.scene.objects.end(),
                                  [](const sim::SceneObject& o) { return o.name == "board"; });
  ASSERT_NE(board, r.scene.objects.end());
  int parts = 0;
  double longest = 0;
  for (const Cluster& cluster : *clusters) {
    const world::Box box = FitBox(cluster.points, cluster.support_height);
    if (!board->box.Contains(box.center, 0.02)) continue;
    ++parts;
    longest = std::max(longest, std::max(box.extents.x(), box.extents.y()));
  }
  EXPECT_EQ(parts, 1);
  EXPECT_GT(longest, 0.6);  // the board is 0.7 m wide
}

TEST(SegmentationTest, SplitsAClusterWiderThanAnObjectInsteadOfDroppingIt) {
  // Two 10 cm cubes 6 mm apart: one cluster at 1.2 cm tolerance, split at half of it.
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 2; ++k) {
    for (int i = 0; i < 20; ++i) {
      for (int j = 0; j < 20; ++j) points.emplace_back(k * 0.106 + 0.005 * i, 0.005 * j, 0.05);
    }
  }
  SegmentationOptions options;
  options.max_object_size = 0.15;
  EXPECT_EQ(EuclideanClusters(points, options).size(), 2u);
  options.max_object_size = 0.5;
  EXPECT_EQ(EuclideanClusters(points, options).size(), 1u);
}

TEST(BoxTest, MinimumAreaRectangleRecoversYaw) {
  const world::Box truth{Eigen::Vector3d(1, 2, 0.1), 0.3, Eigen::Vector3d(0.2, 0.1, 0.2)};
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i <= 20; ++i) {
    for (int j = 0; j <= 10; ++j) {
      points.push_back(truth.ToMap(Eigen::Vector3d(-0.1 + 0.01 * i, -0.05 + 0.01 * j, 0.1)));
    }
  }
  const world::Box box = FitBox(points, 0.0);
  EXPECT_NEAR(box.center.x(), 1.0, 1e-3);
  EXPECT_NEAR(box.center.y(), 2.0, 1e-3);
  EXPECT_NEAR(box.extents.z(), 0.2, 1e-6);
  EXPECT_NEAR(std::remainder(box.yaw - 0.3, std::numbers::pi / 2), 0.0, 0.01);
}

TEST(VisibilityTest, OccludedObjectShowsNoOctant) {
  // table_4 from the front: the cereal box hides the cup.
  Rendered r = RenderAt("table_4", {0, 0, 0});
  const sim::SceneObject& cup = r.scene.objects[0];
  std::vector<Eigen::Vector3d> cup_surface;
  for (int i = 0; i < 36; ++i) {
    const double a = i * std::numbers::pi / 18;
    for (double z : {-0.05, 0.0, 0.05}) {
      cup_surface.push_back(
          cup.box.ToMap(Eigen::Vector3d(0.035 * std::cos(a), 0.035 * std::sin(a), z)));
    }
  }
  EXPECT_EQ(VisibleOctants(cup.box, cup_surface, r.camera, r.frame.cloud, {}), 0u);
  const sim::SceneObject& mug = r.scene.objects[2];
  std::vector<Eigen::Vector3d> mug_front;
  for (double z : {-0.04, -0.02, 0.02, 0.04}) {
    for (double y : {-0.02, -0.01, 0.0, 0.01, 0.02}) {
      mug_front.emplace_back(mug.box.center + Eigen::Vector3d(-0.04 + 0.5 * y * y / 0.04, y, z));
    }
  }
  EXPECT_NE(VisibleOctants(mug.box, mug_front, r.camera, r.frame.cloud, {}), 0u);
}

TEST(DetectorTest, TheTargetScoresAboveTheOtherObjectsFromAStandOffPose) {
  // From the left pose with the lift up, about 1.4 m away, the cup covers some 1500 pixels:
  // too few SIFT keypoints for a homography, so the colour cue decides.
  Rendered r = RenderAt("table_4", {3, 0, 1});
  auto detector = SiftDetector::Create(r.renderer->TargetImages(4, 0.45), {});
  ASSERT_TRUE(detector.ok()) << detector.status();
  const sim::RenderedFrame f = r.renderer->Render(r.camera, {}, nullptr);
  auto score_of = [&](int label) {
    std::vector<int> pixels;
    for (std::size_t i = 0; i < f.labels.size(); ++i) {
      if (f.labels[i] == label) pixels.push_back(static_cast<int>(i));
    }
    auto s = ScorePixels(**detector, f.image, pixels, 1);
    EXPECT_TRUE(s.ok()) << s.status();
    return s.ok() ? s->score : -1.0;
  };
  EXPECT_GE(score_of(0), 0.5);
  for (int k = 1; k < 4; ++k) {
    EXPECT_LT(score_of(k), 0.5) << r.scene.objects[static_cast<std::size_t>(k)].name;
  }
}

TEST(DetectorTest, ASmallTargetSeenThroughSparsePointsKeepsItsColours) {
  // The 3.5 cm eraser from the front pose, its occluder taken away: about 200 pixels. Its
  // points in the fused map are sparser than the image's pixels (here every third pixel
  // across and down), so the mask must fill the gaps between them, but not spill past them
  // into the table around the eraser: that ring is as large as the eraser itself.
  Rendered r = RenderAt("eraser", {0, 0, 0}, 1, {"crackers"});
  auto detector = SiftDetector::Create(r.renderer->TargetImages(4, 0.45), {});
  ASSERT_TRUE(detector.ok()) << detector.status();
  std::vector<bool> present(r.scene.objects.size(), true);
  for (std::size_t k = 0; k < present.size(); ++k)
    present[k] = r.scene.objects[k].name != "crackers";
  const sim::RenderedFrame f = r.renderer->Render(r.camera, present, nullptr);
  auto score_of = [&](int label) {
    std::vector<int> pixels;
    for (std::size_t i = 0; i < f.labels.size(); ++i) {
      const int u = static_cast<int>(i) % f.image.width, v = static_cast<int>(i) / f.image.width;
      if (f.labels[i] == label && u % 3 == 0 && v % 3 == 0) pixels.push_back(static_cast<int>(i));
    }
    if (pixels.empty()) return -1.0;
    auto s = ScorePixels(**detector, f.image, pixels, 2);
    EXPECT_TRUE(s.ok()) << s.status();
    return s.ok() ? s->score : -1.0;
  };
  EXPECT_GE(score_of(0), 0.5);
  for (std::size_t k = 1; k < r.scene.objects.size(); ++k) {
    EXPECT_LT(score_of(static_cast<int>(k)), 0.5) << r.scene.objects[k].name;
  }
}

TEST(PipelineTest, ReportsStableTracksAcrossFrames) {
  Rendered r = RenderAt("table_4", {3, 0, 1});
  auto pipeline = Pipeline::Create(r.scene.workspace, {}, r.renderer->TargetImages(4, 0.45));
  ASSERT_TRUE(pipeline.ok()) << pipeline.status();
  auto first = (*pipeline)->Process(r.frame);
  ASSERT_TRUE(first.ok()) << first.status();
  ASSERT_GE(first->objects.size(), 3u);
  const std::string state = (*pipeline)->SaveState();
  const std::vector<Track> tracks_at_save = (*pipeline)->tracker().tracks();
  Rendered again = RenderAt("table_4", {3, 0, 1}, 2);
  auto second = (*pipeline)->Process(again.frame);
  ASSERT_TRUE(second.ok());
  for (const PerceivedObject& o : second->objects) {
    bool known = false;
    for (const PerceivedObject& p : first->objects) {
      known = known || p.measurement.track_id == o.measurement.track_id;
    }
    EXPECT_TRUE(known) << "track " << o.measurement.track_id << " is new in the same view";
  }
  // A restored pipeline continues with the same tracks.
  auto restored = Pipeline::Create(r.scene.workspace, {}, {});
  ASSERT_TRUE(restored.ok());
  ASSERT_TRUE((*restored)->RestoreState(state).ok());
  const std::vector<Track>& tracks = (*restored)->tracker().tracks();
  ASSERT_EQ(tracks.size(), tracks_at_save.size());
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    EXPECT_EQ(tracks[i].id, tracks_at_save[i].id);
    EXPECT_FALSE(tracks[i].voxels.empty());
    EXPECT_EQ(tracks[i].voxels, tracks_at_save[i].voxels);
  }
  EXPECT_FALSE((*restored)->RestoreState("not a state").ok());
}

TEST(PipelineTest, AStateWithoutVoxelSamplesStillRestores) {
  // The state a server wrote before tracks kept voxels (version 1): one track, no poses, an
  // empty map. Its track matches by geometry.
  world::ByteWriter w;
  w.Put<std::uint32_t>(0x50455246);
  w.Put<std::uint32_t>(1);
  w.Put<std::uint64_t>(2);  // next id
  w.Put<std::uint64_t>(1);
  const world::Box box{Eigen::Vector3d(1.0, 0.0, 0.76), 0.0, Eigen::Vector3d(0.07, 0.07, 0.12)};
  w.Put<std::uint64_t>(1);
  w.Put<int>(3);
  w.PutArray(box.center.data(), 3);
  w.Put(box.yaw);
  w.PutArray(box.extents.data(), 3);
  w.Put<std::uint64_t>(0);
  w.PutBytes(VoxelMap(FusionOptions{}).Serialize());
  Rendered r = RenderAt("table_4", {3, 0, 1});
  auto pipeline = Pipeline::Create(r.scene.workspace, {}, {});
  ASSERT_TRUE(pipeline.ok());
  ASSERT_TRUE((*pipeline)->RestoreState(w.Take()).ok());
  ASSERT_EQ((*pipeline)->tracker().tracks().size(), 1u);
  EXPECT_TRUE((*pipeline)->tracker().tracks()[0].voxels.empty());
  Tracker tracker = (*pipeline)->tracker();
  world::Box moved = box;
  moved.center.x() += 0.02;
  EXPECT_EQ(tracker.Associate(std::vector<Observed>{{moved, {1, 2, 3}}})[0], 1u);
}

// The robot takes the box in front of the cup's pocket away: what perception then sees there
// (the pocket's walls, the cup) must be new objects, not the box's old track, and the box's
// unseen back must leave the map.
TEST(PipelineTest, AnObjectTakenAwayEndsItsTrackAndFreesItsPlace) {
  const world::Configuration front{0, 0, 0};
  const Rendered before = RenderAt("pockets_3", front);
  const Rendered after = RenderAt("pockets_3", front, 2, {"front_b"});
  const Eigen::Vector3d front_b(1.24, 0.0, 0.85);  // on its near half (the face seen)
  auto track_at = [&](const PipelineResult& r) -> std::uint64_t {
    for (const PerceivedObject& o : r.objects) {
      if (o.measurement.box.FootprintContains(front_b.x(), front_b.y())) {
        return o.measurement.track_id;
      }
    }
    return 0;
  };
  auto pipeline = Pipeline::Create(before.scene.workspace, {}, {});
  ASSERT_TRUE(pipeline.ok());
  auto first = (*pipeline)->Process(before.frame);
  ASSERT_TRUE(first.ok()) << first.status();
  const std::uint64_t taken_track = track_at(*first);
  ASSERT_NE(taken_track, 0u);
  const std::size_t voxels = (*pipeline)->map().size();
  auto ended = (*pipeline)->ObjectRemoved(taken_track);
  ASSERT_TRUE(ended.ok()) << ended.status();
  ASSERT_FALSE(ended->empty());
  EXPECT_EQ(ended->front(), taken_track);
  EXPECT_LT((*pipeline)->map().size(), voxels);
  for (const Track& t : (*pipeline)->tracker().tracks()) EXPECT_NE(t.id, taken_track);
  auto second = (*pipeline)->Process(after.frame);
  ASSERT_TRUE(second.ok());
  for (const PerceivedObject& o : second->objects) {
    for (const std::uint64_t gone : *ended) EXPECT_NE(o.measurement.track_id, gone);
  }
  // What the box hid (the pocket's walls and the cup) is there, under new tracks.
  bool behind = false;
  for (const PerceivedObject& o : second->objects) {
    if ((o.measurement.box.center.head<2>() - Eigen::Vector2d(1.34, 0.0)).norm() < 0.08) {
      behind = true;
      EXPECT_GT(o.measurement.track_id, taken_track);
    }
  }
  EXPECT_TRUE(behind);
  // Twice, or an id never given: NOT_FOUND, nothing changes.
  const std::string state = (*pipeline)->SaveState();
  EXPECT_EQ((*pipeline)->ObjectRemoved(taken_track).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ((*pipeline)->ObjectRemoved(9999).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ((*pipeline)->SaveState(), state);
}

TEST(PipelineTest, BadInputIsRefusedAndChangesNothing) {
  Rendered r = RenderAt("table_2", {0, 0, 0});
  auto pipeline = Pipeline::Create(r.scene.workspace, {}, {});
  ASSERT_TRUE(pipeline.ok());
  auto expect_refused = [&](const Frame& f, absl::StatusCode code) {
    auto result = (*pipeline)->Process(f);
    EXPECT_EQ(result.status().code(), code) << result.status();
    EXPECT_EQ((*pipeline)->map().size(), 0u);
  };
  Frame empty = r.frame;
  empty.cloud = PointCloud{};
  expect_refused(empty, absl::StatusCode::kInvalidArgument);
  Frame all_nan = r.frame;
  for (auto& p : all_nan.cloud.points)
    p = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  expect_refused(all_nan, absl::StatusCode::kInvalidArgument);
  Frame mismatched = r.frame;
  Image half;
  half.width = 320;
  half.height = 480;
  half.bgr.assign(std::size_t{320} * 480 * 3, 0);
  mismatched.image = std::move(half);
  expect_refused(mismatched, absl::StatusCode::kInvalidArgument);
  Frame nan_pose = r.frame;
  nan_pose.base_estimate.x = std::numeric_limits<double>::quiet_NaN();
  expect_refused(nan_pose, absl::StatusCode::kInvalidArgument);
  PipelineOptions tight;
  tight.limits.max_points = 1000;
  auto small = Pipeline::Create(r.scene.workspace, tight, {});
  ASSERT_TRUE(small.ok());
  EXPECT_EQ((*small)->Process(r.frame).status().code(), absl::StatusCode::kResourceExhausted);
  PipelineOptions yolo;
  yolo.semantic.model_path = "/nonexistent/yolov5s.onnx";
  yolo.semantic.class_names = {"cup", "box"};
  yolo.target_class = "cup";
  EXPECT_EQ(Pipeline::Create(r.scene.workspace, yolo, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
  yolo.target_class = "teapot";  // not a class of the model
  EXPECT_EQ(Pipeline::Create(r.scene.workspace, yolo, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ImageTest, CorruptOrMisSizedImagesAreRefused) {
  EXPECT_EQ(DecodeImage("not a png", ImageEncoding::kPng, 0, 0).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodeImage(std::string(10, 'x'), ImageEncoding::kBgr8, 2, 2).status().code(),
            absl::StatusCode::kInvalidArgument);
  Image im;
  im.width = 4;
  im.height = 3;
  im.bgr.assign(36, 128);
  const std::string png = EncodePng(im);
  auto back = DecodeImage(png, ImageEncoding::kPng, 4, 3);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->bgr, im.bgr);
  EXPECT_EQ(DecodeImage(png, ImageEncoding::kPng, 5, 3).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodeImage(png.substr(0, png.size() / 2), ImageEncoding::kPng, 0, 0).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// A small file can declare a huge image (a 783 KB PNG once decoded to 16384^2 pixels, +800 MB,
// before its size was checked): the declared size is refused before anything is decoded.
TEST(ImageTest, ADeclaredSizeBeyondTheLimitIsRefusedBeforeDecoding) {
  Image wide;
  wide.width = 9000;
  wide.height = 2;
  wide.bgr.assign(static_cast<std::size_t>(9000 * 2 * 3), 7);
  const auto refused = DecodeImage(EncodePng(wide), ImageEncoding::kPng, 0, 0);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(refused.status().message()).find("declares 9000x2, at most 8192x8192"),
            std::string::npos)
      << refused.status();

  // A PNG whose header claims 16384 x 16384 (its checksum is never reached).
  Image small;
  small.width = 4;
  small.height = 3;
  small.bgr.assign(36, 9);
  std::string bomb = EncodePng(small);
  const std::string side("\0\0\x40\0", 4);                      // 16384, big-endian
  for (std::size_t at : {16u, 20u}) bomb.replace(at, 4, side);  // IHDR's width and height
  EXPECT_NE(std::string(DecodeImage(bomb, ImageEncoding::kPng, 0, 0).status().message())
                .find("declares 16384x16384"),
            std::string::npos);

  // The same claim in a JPEG's frame header, after an APP0 segment.
  const std::string jpeg =
      std::string("\xFF\xD8\xFF\xE0\x00\x04JF", 8) +                // SOI, a 4-byte APP0
      std::string("\xFF\xC0\x00\x11\x08\x40\x00\x40\x00\x03", 10);  // SOF0: 16384 x 16384
  EXPECT_NE(std::string(DecodeImage(jpeg, ImageEncoding::kJpeg, 0, 0).status().message())
                .find("declares 16384x16384"),
            std::string::npos);
  // Neither signature: refused as such, also before decoding.
  EXPECT_NE(std::string(DecodeImage("GIF89a....", ImageEncoding::kPng, 0, 0).status().message())
                .find("not a PNG or JPEG file"),
            std::string::npos);
}

}  // namespace
}  // namespace ferret::perception
