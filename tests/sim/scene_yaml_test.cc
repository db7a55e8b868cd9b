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

// Configurations from which the target shows at least one octant, with `removed` picked away.
int ConfigurationsSeeingTarget(const Scene& scene, std::uint32_t removed) {
  auto model =
      planner::object_search::ObjectSearchModel::Create(scene.workspace, AsKnown(scene), {});
  EXPECT_TRUE(model.ok()) << model.status();
  const world::Workspace& w = scene.workspace;
  int count = 0;
  for (int b = 0; b < static_cast<int>(w.base_poses.size()); ++b) {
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

}  // namespace
}  // namespace ferret::sim
