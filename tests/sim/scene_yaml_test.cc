#include "sim/scene_yaml.h"

#include <string>

#include <gtest/gtest.h>

#include "planner/object_search/object_search_model.h"

namespace ferret::sim {
namespace {

const std::string kSuite = std::string(FERRET_SOURCE_DIR) + "/scenes/";

constexpr const char* kMinimal = R"(
name: tiny
robot: stretch
workspace:
  bounds: {min: [0.6, -0.6, 0.0], max: [1.4, 0.6, 1.5]}
  furniture:
    - {name: shelf, kind: shelf, center: [1.0, 0.0, 0.6], size: [0.4, 1.0, 1.2], levels: [0.4, 0.8]}
  base_poses: [{name: front, pose: [0.0, 0.0, 0.0]}]
  head_presets: [{name: center, pan: 0.0, tilt: 0.3}]
  lift_levels: [{name: low, height: 0.0}]
objects:
  - {name: cup, shape: cylinder, center: [1.0, 0.1, 0.46], size: [0.08, 0.08, 0.12]}
target: cup
)";

TEST(SceneYamlTest, ParsesEveryField) {
  auto scene = ParseSceneYaml(kMinimal);
  ASSERT_TRUE(scene.ok()) << scene.status();
  EXPECT_EQ(scene->name, "tiny");
  EXPECT_EQ(scene->workspace.robot.name, "stretch");
  ASSERT_EQ(scene->workspace.furniture.size(), 1u);
  EXPECT_EQ(scene->workspace.furniture[0].kind, world::Furniture::Kind::kShelf);
  EXPECT_EQ(scene->workspace.furniture[0].SupportHeights(), (std::vector<double>{0.4, 0.8}));
  ASSERT_EQ(scene->objects.size(), 1u);
  EXPECT_EQ(scene->objects[0].shape, SceneObject::Shape::kCylinder);
  EXPECT_TRUE(scene->objects[0].movable);
  EXPECT_EQ(scene->TargetIndex(), 0);
}

TEST(SceneYamlTest, ErrorsNameTheKeyPath) {
  std::string bad = kMinimal;
  bad.replace(bad.find("size: [0.08, 0.08, 0.12]"), 24, "size: [0.08, 0.08]");
  EXPECT_EQ(ParseSceneYaml(bad).status().message(), "objects[0].size: needs 3 numbers");
  bad = kMinimal;
  bad.replace(bad.find("target: cup"), 11, "target: mug");
  EXPECT_EQ(ParseSceneYaml(bad).status().message(), "target 'mug' names no object of the scene");
  bad = kMinimal;
  bad.replace(bad.find("kind: shelf"), 11, "kind: sofa");
  EXPECT_NE(ParseSceneYaml(bad).status().message().find("workspace.furniture[0].kind"),
            std::string::npos);
  bad = std::string(kMinimal) +
        "  - {name: mug, shape: box, center: [1.02, 0.1, 0.46], size: [0.08, 0.08, 0.12]}\n";
  bad.replace(bad.find("target: cup\n"), 12, "");
  bad += "target: cup\n";
  EXPECT_EQ(ParseSceneYaml(bad).status().message(),
            "objects[0] ('cup') and objects[1] ('mug') cut into each other by more than 0.005 m");
  EXPECT_EQ(ParseSceneYaml("[1, 2").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(LoadSceneFile("/nonexistent.yaml").status().code(), absl::StatusCode::kNotFound);
}

// The suite is what the benchmarks run: every scene loads, and each is the kind of problem it
// claims to be, checked with the model's own visibility.
std::vector<planner::object_search::KnownObject> AsKnown(const Scene& scene) {
  std::vector<planner::object_search::KnownObject> known;
  for (const SceneObject& o : scene.objects) known.push_back({o.box, o.movable ? 0.9 : 0.0});
  return known;
}

// Configurations from which the target shows at least one octant, with `removed` picked away;
// only those at base pose `base` when it is >= 0.
int ConfigurationsSeeingTarget(const Scene& scene, std::uint32_t removed, int base = -1) {
  auto model =
      planner::object_search::ObjectSearchModel::Create(scene.workspace, AsKnown(scene), {});
  EXPECT_TRUE(model.ok()) << model.status();
  const world::Workspace& w = scene.workspace;
  int count = 0;
  for (int b = 0; b < static_cast<int>(w.base_poses.size()); ++b) {
    if (base >= 0 && b != base) continue;
    for (int h = 0; h < static_cast<int>(w.head_presets.size()); ++h) {
      for (int l = 0; l < static_cast<int>(w.lift_levels.size()); ++l) {
        planner::object_search::SearchState s;
        s.base = static_cast<std::int8_t>(b);
        s.head = static_cast<std::int8_t>(h);
        s.lift = static_cast<std::int8_t>(l);
        s.target = static_cast<std::int8_t>(scene.TargetIndex());
        s.removed = removed;
        count += model->VisibleOctants(s, scene.TargetIndex()) != 0 ? 1 : 0;
      }
    }
  }
  return count;
}

TEST(SceneSuiteTest, ObjectCountScenesHideTheTargetFromTheStart) {
  for (int n : {2, 4, 6, 8, 10}) {
    auto scene = LoadSceneFile(kSuite + "table_" + std::to_string(n) + ".yaml");
    ASSERT_TRUE(scene.ok()) << scene.status();
    EXPECT_EQ(scene->objects.size(), static_cast<std::size_t>(n));
    const int total = scene->workspace.num_configurations();
    const int seeing = ConfigurationsSeeingTarget(*scene, 0);
    EXPECT_GT(seeing, 0) << n << " objects: the target must be findable without removals";
    EXPECT_LT(seeing, total) << n << " objects: the target must not be visible from everywhere";
    // Not from the starting configuration: the robot has to search.
    auto model =
        planner::object_search::ObjectSearchModel::Create(scene->workspace, AsKnown(*scene), {});
    planner::object_search::SearchState start;
    start.target = static_cast<std::int8_t>(scene->TargetIndex());
    EXPECT_EQ(model->VisibleOctants(start, scene->TargetIndex()), 0u) << n;
  }
}

TEST(SceneSuiteTest, HiddenScenesNeedARemovalFirst) {
  for (const char* name : {"hidden_1", "hidden_2"}) {
    auto scene = LoadSceneFile(kSuite + name + ".yaml");
    ASSERT_TRUE(scene.ok()) << scene.status();
    EXPECT_EQ(ConfigurationsSeeingTarget(*scene, 0), 0) << name;
    // Removing the box in front (object 1) opens a view.
    EXPECT_GT(ConfigurationsSeeingTarget(*scene, 1u << 1), 0) << name;
  }
}

int IndexOf(const Scene& scene, const std::string& name) {
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    if (scene.objects[i].name == name) return static_cast<int>(i);
  }
  ADD_FAILURE() << scene.name << " has no object " << name;
  return 0;
}

std::uint32_t Removed(const Scene& scene, std::initializer_list<const char*> names) {
  std::uint32_t mask = 0;
  for (const char* n : names) mask |= 1u << IndexOf(scene, n);
  return mask;
}

Scene Load(const std::string& name) {
  auto scene = LoadSceneFile(kSuite + name + ".yaml");
  EXPECT_TRUE(scene.ok()) << name << ": " << scene.status();
  return scene.ok() ? *scene : Scene{};
}

TEST(SceneSuiteTest, ShelvesHideTheTargetOnALowerBoard) {
  for (const char* name : {"shelf_2", "shelf_3"}) {
    const Scene scene = Load(name);
    const world::Box& target = scene.objects[static_cast<std::size_t>(scene.TargetIndex())].box;
    double lowest = 1e9;
    for (const world::Furniture& f : scene.workspace.furniture) {
      if (f.kind == world::Furniture::Kind::kShelf) lowest = std::min(lowest, f.shelf_levels[0]);
    }
    EXPECT_NEAR(target.center.z() - target.extents.z() / 2, lowest, 1e-6) << name;
    // Hidden from the start and from most configurations: the robot has to look for it.
    EXPECT_EQ(ConfigurationsSeeingTarget(scene, 0, 0), 0) << name;
    EXPECT_LE(ConfigurationsSeeingTarget(scene, 0) * 4, scene.workspace.num_configurations())
        << name;
  }
  // Taking the box in front of the cup away opens more views.
  const Scene three = Load("shelf_3"), two = Load("shelf_2");
  EXPECT_GT(ConfigurationsSeeingTarget(three, Removed(three, {"flour"})),
            ConfigurationsSeeingTarget(three, 0));
  EXPECT_GT(ConfigurationsSeeingTarget(two, Removed(two, {"rice"})),
            ConfigurationsSeeingTarget(two, 0));
}

TEST(SceneSuiteTest, CrowdedTablesRevealTheTargetAfterRemovals) {
  for (int n : {12, 16}) {
    const Scene scene = Load("table_" + std::to_string(n));
    EXPECT_EQ(scene.objects.size(), static_cast<std::size_t>(n));
    EXPECT_EQ(ConfigurationsSeeingTarget(scene, 0), 0) << n;
    EXPECT_EQ(ConfigurationsSeeingTarget(scene, Removed(scene, {"front_row"})), 0) << n;
    EXPECT_GT(ConfigurationsSeeingTarget(scene, Removed(scene, {"front_row", "back_row"})), 0) << n;
  }
}

TEST(SceneSuiteTest, HeavyWallIsSeenFromOneBasePoseOnly) {
  const Scene scene = Load("heavy_wall");
  const int seeing = ConfigurationsSeeingTarget(scene, 0);
  EXPECT_GT(seeing, 0);
  EXPECT_EQ(ConfigurationsSeeingTarget(scene, 0, 4), seeing);  // base pose "right"
  for (const char* name : {"board", "crate", "pot"}) {
    EXPECT_FALSE(scene.objects[static_cast<std::size_t>(IndexOf(scene, name))].movable);
  }
}

TEST(SceneSuiteTest, CounterHidesTheTargetBehindTheFarBox) {
  const Scene scene = Load("counter_l");
  const int seeing = ConfigurationsSeeingTarget(scene, 0);
  EXPECT_EQ(ConfigurationsSeeingTarget(scene, 0, 0), 0);
  EXPECT_LE(seeing * 10, scene.workspace.num_configurations());
  EXPECT_GT(ConfigurationsSeeingTarget(scene, Removed(scene, {"b_box0"})), seeing);
}

TEST(SceneSuiteTest, SmallTargetAndSameClassDistractors) {
  const Scene eraser = Load("eraser");
  const world::Box& e = eraser.objects[static_cast<std::size_t>(eraser.TargetIndex())].box;
  EXPECT_LT(std::min(e.extents.x(), e.extents.y()), 0.04);
  EXPECT_EQ(ConfigurationsSeeingTarget(eraser, 0, 0), 0);  // not from the start pose
  const Scene cups = Load("cups_3");
  int same_class = 0;
  for (const SceneObject& o : cups.objects) same_class += o.class_name == "cup" ? 1 : 0;
  EXPECT_EQ(same_class, 4);
  EXPECT_EQ(ConfigurationsSeeingTarget(cups, 0, 0), 0);
}

}  // namespace
}  // namespace ferret::sim
