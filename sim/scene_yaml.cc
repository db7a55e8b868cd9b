#include "sim/scene_yaml.h"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

namespace ferret::sim {
namespace {

// A parse error that carries the key path; caught at the module edge.
struct ParseError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

[[noreturn]] void Fail(const std::string& path, const std::string& what) {
  throw ParseError(path + ": " + what);
}

double Number(const YAML::Node& n, const std::string& path) {
  if (!n || !n.IsScalar()) Fail(path, "needs a number");
  try {
    return n.as<double>();
  } catch (const YAML::Exception&) {
    Fail(path, "needs a number, got '" + n.Scalar() + "'");
  }
}

double NumberOr(const YAML::Node& parent, const char* key, double fallback,
                const std::string& path) {
  const YAML::Node n = parent[key];
  return n ? Number(n, path + "." + key) : fallback;
}

std::string Text(const YAML::Node& n, const std::string& path) {
  if (!n || !n.IsScalar()) Fail(path, "needs a string");
  return n.Scalar();
}

bool Flag(const YAML::Node& parent, const char* key, bool fallback, const std::string& path) {
  const YAML::Node n = parent[key];
  if (!n) return fallback;
  try {
    return n.as<bool>();
  } catch (const YAML::Exception&) {
    Fail(path + "." + key, "needs true or false");
  }
}

Eigen::Vector3d Vec3(const YAML::Node& n, const std::string& path) {
  if (!n || !n.IsSequence() || n.size() != 3) Fail(path, "needs 3 numbers");
  return {Number(n[0], path + "[0]"), Number(n[1], path + "[1]"), Number(n[2], path + "[2]")};
}

YAML::Node Sequence(const YAML::Node& n, const std::string& path) {
  if (!n || !n.IsSequence()) Fail(path, "needs a list");
  return n;
}

world::Furniture::Kind FurnitureKind(const std::string& s, const std::string& path) {
  if (s == "table") return world::Furniture::Kind::kTable;
  if (s == "shelf") return world::Furniture::Kind::kShelf;
  if (s == "wall") return world::Furniture::Kind::kWall;
  if (s == "obstacle") return world::Furniture::Kind::kObstacle;
  Fail(path, "unknown kind '" + s + "' (table, shelf, wall, obstacle)");
}

world::RobotModel Robot(const YAML::Node& n) {
  if (!n) return world::FetchLike();
  const std::string name = n.IsScalar() ? n.Scalar() : Text(n["model"], "robot.model");
  auto robot = world::RobotModelByName(name);
  if (!robot.ok()) Fail("robot", std::string(robot.status().message()));
  if (n.IsMap()) {
    robot->arm_reach = NumberOr(n, "arm_reach", robot->arm_reach, "robot");
    robot->gripper_max_opening =
        NumberOr(n, "gripper_max_opening", robot->gripper_max_opening, "robot");
    if (n["head_position"]) robot->head_position = Vec3(n["head_position"], "robot.head_position");
  }
  return *robot;
}

world::Workspace ParseWorkspace(const YAML::Node& n) {
  if (!n || !n.IsMap()) Fail("workspace", "needs a mapping");
  world::Workspace w;
  const YAML::Node bounds = n["bounds"];
  if (!bounds || !bounds.IsMap()) Fail("workspace.bounds", "needs {min: [x,y,z], max: [x,y,z]}");
  w.bounds_min = Vec3(bounds["min"], "workspace.bounds.min");
  w.bounds_max = Vec3(bounds["max"], "workspace.bounds.max");
  if (const YAML::Node f = n["furniture"]) {
    const YAML::Node list = Sequence(f, "workspace.furniture");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string p = fmt::format("workspace.furniture[{}]", i);
      const YAML::Node& e = list[i];
      world::Furniture item;
      item.name = Text(e["name"], p + ".name");
      item.kind = FurnitureKind(Text(e["kind"], p + ".kind"), p + ".kind");
      item.box.center = Vec3(e["center"], p + ".center");
      item.box.extents = Vec3(e["size"], p + ".size");
      item.box.yaw = NumberOr(e, "yaw", 0.0, p);
      item.board_thickness = NumberOr(e, "board", 0.02, p);
      if (const YAML::Node levels = e["levels"]) {
        const YAML::Node l = Sequence(levels, p + ".levels");
        for (std::size_t k = 0; k < l.size(); ++k) {
          item.shelf_levels.push_back(Number(l[k], fmt::format("{}.levels[{}]", p, k)));
        }
      }
      if (item.kind == world::Furniture::Kind::kShelf && item.shelf_levels.empty()) {
        Fail(p + ".levels", "a shelf needs at least one level");
      }
      w.furniture.push_back(std::move(item));
    }
  }
  const YAML::Node bases = Sequence(n["base_poses"], "workspace.base_poses");
  for (std::size_t i = 0; i < bases.size(); ++i) {
    const std::string p = fmt::format("workspace.base_poses[{}]", i);
    const Eigen::Vector3d pose = Vec3(bases[i]["pose"], p + ".pose");
    w.base_poses.push_back({Text(bases[i]["name"], p + ".name"), pose.x(), pose.y(), pose.z()});
  }
  const YAML::Node heads = Sequence(n["head_presets"], "workspace.head_presets");
  for (std::size_t i = 0; i < heads.size(); ++i) {
    const std::string p = fmt::format("workspace.head_presets[{}]", i);
    w.head_presets.push_back({Text(heads[i]["name"], p + ".name"),
                              Number(heads[i]["pan"], p + ".pan"),
                              Number(heads[i]["tilt"], p + ".tilt")});
  }
  const YAML::Node lifts = Sequence(n["lift_levels"], "workspace.lift_levels");
  for (std::size_t i = 0; i < lifts.size(); ++i) {
    const std::string p = fmt::format("workspace.lift_levels[{}]", i);
    w.lift_levels.push_back(
        {Text(lifts[i]["name"], p + ".name"), Number(lifts[i]["height"], p + ".height")});
  }
  if (const YAML::Node init = n["initial"]) {
    w.initial.base = static_cast<int>(NumberOr(init, "base", 0, "workspace.initial"));
    w.initial.head = static_cast<int>(NumberOr(init, "head", 0, "workspace.initial"));
    w.initial.lift = static_cast<int>(NumberOr(init, "lift", 0, "workspace.initial"));
  }
  return w;
}

Scene Parse(const YAML::Node& root) {
  if (!root.IsMap()) Fail("scene", "needs a mapping at the top level");
  Scene scene;
  scene.name = root["name"] ? Text(root["name"], "name") : "";
  scene.workspace = ParseWorkspace(root["workspace"]);
  scene.workspace.robot = Robot(root["robot"]);
  const YAML::Node objects = Sequence(root["objects"], "objects");
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const std::string p = fmt::format("objects[{}]", i);
    const YAML::Node& e = objects[i];
    SceneObject o;
    o.name = Text(e["name"], p + ".name");
    const std::string shape = e["shape"] ? Text(e["shape"], p + ".shape") : "box";
    if (shape == "box") {
      o.shape = SceneObject::Shape::kBox;
    } else if (shape == "cylinder") {
      o.shape = SceneObject::Shape::kCylinder;
    } else {
      Fail(p + ".shape", "unknown shape '" + shape + "' (box, cylinder)");
    }
    o.box.center = Vec3(e["center"], p + ".center");
    o.box.extents = Vec3(e["size"], p + ".size");
    o.box.yaw = NumberOr(e, "yaw", 0.0, p);
    o.class_name = e["class"] ? Text(e["class"], p + ".class") : "";
    o.movable = Flag(e, "movable", true, p);
    o.heavy = Flag(e, "heavy", false, p);
    scene.objects.push_back(std::move(o));
  }
  scene.target = Text(root["target"], "target");
  return scene;
}

}  // namespace

absl::StatusOr<Scene> ParseSceneYaml(std::string_view text) {
  Scene scene;
  try {
    scene = Parse(YAML::Load(std::string(text)));
  } catch (const ParseError& e) {
    return absl::InvalidArgumentError(e.what());
  } catch (const YAML::Exception& e) {
    return absl::InvalidArgumentError(fmt::format("scene YAML: {}", e.what()));
  }
  if (absl::Status s = scene.Validate(); !s.ok()) return s;
  return scene;
}

absl::StatusOr<Scene> LoadSceneFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(fmt::format("cannot read scene file '{}'", path));
  std::stringstream buffer;
  buffer << in.rdbuf();
  auto scene = ParseSceneYaml(buffer.str());
  if (!scene.ok()) {
    return absl::Status(scene.status().code(),
                        fmt::format("{}: {}", path, std::string(scene.status().message())));
  }
  return scene;
}

}  // namespace ferret::sim
