// A small hand-made workspace for the world and planner tests: a 0.8 x 1.2 m table whose top is at
// 0.7 m, centred at (1, 0); four stand-off poses around it (front, left, right, back), three
// head presets and two lift levels of a Fetch-like robot.
#pragma once

#include <cmath>
#include <numbers>

#include "world/workspace.h"

namespace ferret::world {

inline Workspace TableWorkspace() {
  Workspace w;
  w.bounds_min = {0.6, -0.6, 0.0};
  w.bounds_max = {1.4, 0.6, 1.5};
  Furniture table;
  table.name = "table";
  table.kind = Furniture::Kind::kTable;
  table.box.center = {1.0, 0.0, 0.35};
  table.box.extents = {0.8, 1.2, 0.7};
  w.furniture.push_back(table);
  const double pi = std::numbers::pi;
  w.base_poses = {{"front", 0.0, 0.0, 0.0},
                  {"left", 1.0, -1.3, pi / 2},
                  {"right", 1.0, 1.3, -pi / 2},
                  {"back", 2.0, 0.0, pi}};
  w.head_presets = {{"center", 0.0, 0.45}, {"left", 0.35, 0.45}, {"right", -0.35, 0.45}};
  w.lift_levels = {{"low", 0.0}, {"high", 0.3}};
  w.robot = FetchLike();
  return w;
}

// An upright box standing on the table top.
inline Box OnTable(double x, double y, double sx, double sy, double sz, double yaw = 0.0) {
  Box b;
  b.center = {x, y, 0.7 + sz / 2};
  b.extents = {sx, sy, sz};
  b.yaw = yaw;
  return b;
}

}  // namespace ferret::world

// The object-search tests name them as the model's own world types.
namespace ferret::planner::object_search {
using world::OnTable;
using world::TableWorkspace;
}  // namespace ferret::planner::object_search
